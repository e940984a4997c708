"""Experiments: the runs that measure the system against the paper and beyond.

:mod:`.battery` runs Table 1's demonstrations and draws Figures 6-8; :mod:`.sweep` finds
the smallest network each demonstration runs on; :mod:`.memory` splits the machine's
memory into short and long term and damages it; :mod:`.runner` runs independent tasks one
after another or on a Dask cluster; :mod:`.engine_demo` shows the engine alone. Takes
the stages below; returns tables (CSV, markdown) and figures.
"""
