ifproc_rtl_pkg.sv
ifproc_requant.sv
ifproc_floordiv.sv
ifproc_loadproc.sv
ifproc_path.sv
ifproc_top.sv
ifproc_axil_top.sv
