"""evsim's Python side: the FMPy master (``harness``), the report (``report``) and the Dask
sweep (``dask_sweep``) of the evsim FMUs and their system, dist/Mamba.ssp."""
