"""LTS pictures: Graphviz text (:mod:`~dcaverify.draw.dot`) and its rendering to SVG/PNG
(:mod:`~dcaverify.draw.render`)."""

from dcaverify.draw.dot import Drawing, Options, running_set, side_by_side, to_dot, trace_path
from dcaverify.draw.render import PictureError, render, write_picture

__all__ = [
    "Drawing",
    "Options",
    "PictureError",
    "render",
    "running_set",
    "side_by_side",
    "to_dot",
    "trace_path",
    "write_picture",
]
