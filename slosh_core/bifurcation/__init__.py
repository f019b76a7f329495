"""Bifurcations of the planar response: the diagram at one ``E_ex`` and the bifurcation set in ``(ν_x, E_ex)``.

- :mod:`~slosh_core.bifurcation.diagram`: :func:`bifurcation_points` → :class:`BifurcationDiagram` (planar
  branch, special points, swirl branches; paper Fig. 9);
- :mod:`~slosh_core.bifurcation.boundary`: :func:`bifurcation_set` → :class:`BifurcationSet` (the region of
  unstable planar response and ``E_min``; paper Fig. 10), with :class:`BifurcationSetOptions`;
- :mod:`~slosh_core.bifurcation.planar_batch`: planar orbits and their nonplanar test over many lanes.
"""

from .boundary import BifurcationSet, BifurcationSetOptions, GridNode, bifurcation_set
from .diagram import BifurcationDiagram, PlanarBranch, SwirlBranch, bifurcation_points

__all__ = [
    "BifurcationDiagram",
    "BifurcationSet",
    "BifurcationSetOptions",
    "GridNode",
    "PlanarBranch",
    "SwirlBranch",
    "bifurcation_points",
    "bifurcation_set",
]
