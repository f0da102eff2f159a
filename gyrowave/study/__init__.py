"""The study: a grid of cells planned, computed, written and read back.

- :mod:`~gyrowave.study.grid`: the ``[sweep]`` section as a validated :class:`SweepSpec`.
- :mod:`~gyrowave.study.plan`: chunk planning, the memory and size estimates, the dry run.
- :mod:`~gyrowave.study.executors`: the threads and Dask executors that compute the chunks.
- :mod:`~gyrowave.study.sweeper`: the sweep loop (resume, interruption, writing).
- :mod:`~gyrowave.study.cube`: the cube file (its schema, creation, writing, resume check).
- :mod:`~gyrowave.study.files`: what a file is (cube, run file, tune record) and the live
  (SWMR) reading of a cube being written.
- :mod:`~gyrowave.study.run`: single runs (``gyrowave.simulate``) and the run file.

Importing the package imports none of them (no JAX at ``import gyrowave.study``).
"""
