"""The paper's analysis (`ifproc paper`): its equations, tables and figures from this package's simulations."""
