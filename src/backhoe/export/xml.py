"""XML helpers shared by the URDF and MJCF writers: exact numbers, elements, serialisation."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

__all__ = ["num", "element", "serialise"]


def num(x) -> str:
    """Numbers as text that reads back to the same floats (repr: 17 significant digits)."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(np.asarray(x, dtype=float)).ravel())


def element(parent, tag: str, **attrs) -> ET.Element:
    """A child element; attributes that are not strings are written with :func:`num`."""
    text = {k.rstrip("_"): v if isinstance(v, str) else num(v) for k, v in attrs.items()}
    if parent is None:
        return ET.Element(tag, text)
    return ET.SubElement(parent, tag, text)


def serialise(root: ET.Element, comment: str) -> str:
    """The document as indented text with an XML declaration and a leading comment."""
    # "--" may not appear inside an XML comment
    root.insert(0, ET.Comment(f"\n{comment.replace('--', '- -')}\n"))
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
