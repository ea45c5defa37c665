"""DextGen's command line, above the library packages.

:mod:`dextgen.cli` is the ``dextgen`` command and :mod:`dextgen.retarget_cli` the
``dextgen-retarget`` command. A command line joins packages (``dextgen train`` runs
:mod:`policies`, ``dextgen render`` a :mod:`dextgen_ctrl` env with a trained policy, ``bench``
the :mod:`benchmarks`), so it lives here, on top: the libraries ``dextgen_ctrl``,
``retargeting`` and ``policies`` import neither this package nor the benchmarks.
Importing ``dextgen`` alone imports nothing else.
"""
