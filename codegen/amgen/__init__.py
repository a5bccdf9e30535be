"""amgen: derive an aerial manipulator's Euler-Lagrange terms with CasADi and emit C.

Build time only: `make codegen` runs it; `cargo build` never needs Python.
"""

__version__ = "0.1.0"
