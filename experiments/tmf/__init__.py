"""The TMF paper's experiment in simulation (Benli, Spidalieri, Motai): stereo IR, the O-D fusion, their average
and MAP at three ranges, and the occlusion (Tables IV, V and VII). The README's "Multi-robot thermal fusion" section
reports it.

* :mod:`experiments.tmf.experiment`: one run of the scenario, configured by a frozen
  :class:`experiments.tmf.experiment.TmfSettings` (the choices of method and the noise model), and its tables;
* :mod:`experiments.tmf.trials`: the run over drawn stances (``--trials N``), means with bootstrap intervals;
* :mod:`experiments.tmf.calibrate`: the noise model's fit against the simulator's truth (``--calibrate``);
* :mod:`experiments.tmf.omni_legs`: the legs' midpoint in the ring image (two cylinders fitted below the horizon);
* :mod:`experiments.tmf.reliability`: the paper's eq. 6 reliability weights and the weighted position;
* :mod:`experiments.tmf.plot_trials`: the picture of every trial (``--plot``);
* :mod:`experiments.tmf.cli`: the command line (``target-tracker experiment tmf``).

Nothing here is imported by the product's modules (``app/cli.py`` imports :mod:`experiments.tmf.cli` inside the
``experiment`` command only).
"""
