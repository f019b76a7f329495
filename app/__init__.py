"""The slosh dashboard (``panel serve app``): views, widgets and wiring over :mod:`slosh_core`.

Served as a directory app, this package is loaded under a name Bokeh chooses, so modules inside it import
each other relatively. Nothing here computes physics: every number comes from :mod:`slosh_core`.
"""
