ifproc_rtl_pkg.vhd
ifproc_requant.vhd
ifproc_floordiv.vhd
ifproc_loadproc.vhd
ifproc_path.vhd
ifproc_top.vhd
ifproc_axil_top.vhd
