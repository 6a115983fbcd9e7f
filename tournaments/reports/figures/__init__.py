"""Every figure of the arena, drawn with matplotlib's object API (a bare :class:`~matplotlib.figure.Figure`
renders with Agg: no pyplot, no display, no global state, so any process can draw, a container's
included) and returned as PNG bytes (:func:`~tournaments.reports.figures.style.to_png`); the caller writes
them (:func:`arena.core.files.write_bytes`) or embeds them in a report.

* :mod:`~tournaments.reports.figures.curves`: learning curves, over seeds or of one training run;
* :mod:`~tournaments.reports.figures.league`: the pendulum league's θ traces and safety violations;
* :mod:`~tournaments.reports.figures.tournament`: a tournament's ratings and head-to-head matrix, a
  match's game rewards.
"""
