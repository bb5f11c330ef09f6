"""Studies of the engine, beside it: benchmarks (``bench``) and the paper's evidence (``paper``).

Nothing in the engine (``geometry``, ``tool``, ``flow``, ``sculpt``) or in
the headless scenes imports this package (import-linter's layers contract in
``pyproject.toml``); the command line (``curlsculpt bench``) and the scene
registry (the paper's figure scenes) do.
"""
