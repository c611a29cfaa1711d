"""Command-line interface of cgfem (console script ``cgfem = cgfem_cli.main:cli``)."""
