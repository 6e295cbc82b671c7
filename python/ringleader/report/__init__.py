"""What a run recorded, turned into numbers and files: metrics (``metrics``), figures
(``plot``), trajectory.csv / metrics.json / plot.png written atomically (``output``).

Reads :mod:`ringleader.results` and the scenario; computes no control force.
"""
