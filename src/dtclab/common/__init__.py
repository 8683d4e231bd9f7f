"""What every part shares and that imports nothing of dtclab: the error types, the record layouts
of the compiled engine and controllers, and whole-or-nothing result files and directories.

Modules: ``errors`` (DtclabInputError, DtclabRunError), ``records`` (numpy structured dtypes the
kernels read and write), ``outdir`` (atomic files and directories, the ``.dtclab`` manifest: who
may replace what), ``interrupts`` (SIGINT / SIGTERM as an exception; held back while a result is
published), ``kernelcache`` (the numba cache directory keyed on the source compiled code can reach).
"""
