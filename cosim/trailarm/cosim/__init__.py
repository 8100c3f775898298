"""A generic FMI 2.0 co-simulation master: SSP 1.0 systems of FMU 2.0 CS units stepped at a fixed step.

* :mod:`trailarm.cosim.ssp` -- SSP/SSD/SSV loading, validation and writing;
* :mod:`trailarm.cosim.fmi` -- FMU archives and instances over FMPy's raw FMI 2.0 calls;
* :mod:`trailarm.cosim.master` -- Gauss-Seidel and Jacobi stepping on an integer step counter;
* :mod:`trailarm.cosim.recorder` -- streamed CSV + JSON sidecar results, progress bar, step hooks.

Knows nothing of this project's models, controller or ride metrics: it imports only the standard library, numpy,
lxml, fmpy and tqdm (``tests/test_architecture.py`` checks it).
"""
