"""Figures of robustjump: the only subpackage that imports matplotlib.

The plotting functions draw results and compute nothing: what needs the model (preimage
backgrounds, continuous swings, animation frames) comes from :mod:`robustjump.views` or
the pipeline's results.  They use matplotlib's object-oriented API (a
:class:`matplotlib.figure.Figure` made without pyplot when no ``ax`` is given), so no
backend is selected or needed: a notebook keeps its own.  One module per topic, e.g.
:mod:`robustjump.plots.preimage`; every plotting function takes ``ax=None`` and returns
what it drew, and each ``figure_*`` function is one figure as every command writes it.  One
style for all of them (rcParams, axis labels "symbol [unit]", plan colours, legends outside
the axes, saving in PNG, PDF or SVG) is set in :mod:`robustjump.plots.style`.
"""
