"""Analysis: the thesis's figures and reports from what the commands write.

* :mod:`~follower.analysis.run_data`: a run folder loaded (recording, meta, metrics, scene)
  and the frame transforms (scene S -> world W, mounts from ``meta.json``);
* :mod:`~follower.analysis.run_figures`: figs. 5.3-5.6 and 5.8 (estimate, distance, bearing,
  odometry, paths), 4.1-4.2 (VFH+ at a chosen time) and the planner/controller timeline;
* :mod:`~follower.analysis.bench_figures`: fig. 5.1 / table 5.1's rate curves of the
  detector bench;
* :mod:`~follower.analysis.sweep_plots`: a sweep folder loaded, each metric's distribution per
  scene and ``--set`` combination, the success rates;
* :mod:`~follower.analysis.report`: ``follower report``: every figure as PNG and
  ``report.md``.

Every plot function returns a ``matplotlib.figure.Figure`` on an Agg canvas (no pyplot).
"""
