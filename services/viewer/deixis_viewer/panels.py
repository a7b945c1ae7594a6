"""The fields' panels kept in step with the elements the activations name: the layout, the axes under each
field's picture and the style of each node's line.

Why a class of its own: a model decides its fields and nodes (elements.py), so what the page shows can change
with the first activation of a model (or with a field that appears later); this is the one place that notices
and sends Rerun the layout, axes and series styles again, and only then, so the paper model's page, laid out
before any message came, is never redrawn. The recording stream is passed in at each call (tests swap it).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

from deixis_proto import FieldActivation

from .axes import log_axes
from .elements import Elements
from .layout import blueprint

Geometry = tuple[float, float, int]  # x_min_rad, x_max_rad, samples


class Panels:
    """The elements seen (`elements`), those laid out (`shown`), the field geometry the axes were drawn for."""

    def __init__(self, rows: int, log: logging.Logger) -> None:
        self.rows, self.log = rows, log
        self.elements = Elements()  # the fields and nodes the activations named so far
        self.shown = Elements.paper()  # those the layout shows: the paper model's until an activation says more
        self.styled: set[str] = set()  # the nodes whose series style is logged
        self.geometry: Geometry | None = None

    def layout(self) -> rrb.Blueprint:
        return blueprint(elements=self.shown)

    def start(self, rec: Any) -> None:
        """The node styles of the layout shown before any activation."""
        self._style_nodes(rec, self.shown.nodes, self.shown)

    def learn(self, rec: Any, m: FieldActivation) -> Geometry:
        """Take one activation's element names and geometry: axes and series styles for new ones, the layout
        again when its set of fields or nodes differs from the one shown. Returns the geometry."""
        geometry = (m.x_min_rad, m.x_max_rad, m.samples)
        new_fields, new_nodes = self.elements.learn(m.fields, m.nodes)
        self._style_nodes(rec, new_nodes, self.elements)
        if geometry != self.geometry:
            self.geometry = geometry
            log_axes(rec, *geometry, rows=self.rows, fields=self.elements.fields)
        elif new_fields:
            log_axes(rec, *geometry, rows=self.rows, fields=new_fields, now=False)
        if (self.elements.fields, self.elements.nodes) != (self.shown.fields, self.shown.nodes):
            self.shown = Elements(self.elements.fields, self.elements.nodes)
            rec.send_blueprint(blueprint(elements=self.elements))
            self.log.info("layout for fields %s and nodes %s", ", ".join(self.shown.fields),
                          ", ".join(self.shown.nodes))
        return geometry

    def _style_nodes(self, rec: Any, names: Iterable[str], elements: Elements) -> None:
        """Every node is one series of the one `nodes` entity (a row per snapshot in `elements.nodes`' order: one
        chunk per flush for the page to ingest, not one per node), so a new node restyles them all."""
        if set(names) - self.styled:
            self.styled.update(names)
            rec.log("nodes", rr.SeriesLines(names=[elements.node_title(n) for n in elements.nodes],
                                            colors=[elements.node_colour(n) for n in elements.nodes]), static=True)
