"""Inspecting a search tree: nested dicts (JSON), Graphviz DOT text and a self-contained HTML explorer.

A history node becomes ``{"id", "visits", "arrivals", "particles", "observation", "actions": [...]}``, each action
``{"action", "n", "q", "children": [history nodes]}``. Actions and observations are converted to JSON values
(numbers, lists for arrays, ``repr`` for anything else).
"""

from __future__ import annotations

import json
import math
import numbers
from pathlib import Path
from typing import Any

import numpy as np

from pomdpkit.views import tree_page, write

from .tree import SearchTree


def jsonable(value: Any) -> Any:
    """``value`` as a JSON value: numbers, strings, None, lists (arrays, tuples), else its ``repr``."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        v = float(value)
        return v if math.isfinite(v) else repr(v)
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    return repr(value)


class TreeView:
    """A read-only view of a tree from one of its history nodes; the planner never changes a tree it handed out."""

    def __init__(self, tree: SearchTree, root: int = 0):
        self.tree = tree
        self.root = root

    def to_dict(self, max_depth: int | None = None) -> dict:
        """The tree as nested dicts, down to ``max_depth`` actions below the root (None: all of it)."""
        return _history_dict(self.tree, self.root, 0, max_depth)

    def to_json(self, max_depth: int | None = None, **dumps_options: Any) -> str:
        """The tree of :meth:`to_dict` as JSON text (``dumps_options`` go to ``json.dumps``)."""
        return json.dumps(self.to_dict(max_depth), **dumps_options)

    def to_html(self, path: str | Path | None = None, max_depth: int | None = None,
                title: str = "Search tree") -> str:
        """The tree explorer: one self-contained HTML page (no server, no network) whose rows expand and collapse,
        showing per history node its visits N and particles, per action its visits n, value q and share n / N,
        edges labelled by observation. Written to ``path`` when given; the HTML text is returned either way."""
        text = tree_page(_finite(self.to_dict(max_depth)), title=title, max_depth=max_depth)
        if path is not None:
            write(text, path)
        return text

    def to_dot(self, max_depth: int | None = 2) -> str:
        """Graphviz DOT text: ellipses for histories (N), boxes for actions (action, n, q), edges labelled by
        observation. ``max_depth`` limits the size (default 2 action levels; None for everything)."""
        return to_dot(self.to_dict(max_depth))


def _history_dict(tree: SearchTree, h: int, depth: int, max_depth: int | None) -> dict:
    node = {
        "id": h,
        "visits": tree.h_visits[h],
        "arrivals": tree.h_arrivals[h],
        "particles": len(tree.h_particles[h]),
        "observation": jsonable(tree.h_observation[h]),
        "actions": [],
    }
    for a in tree.h_actions[h]:
        children = []
        if max_depth is None or depth < max_depth:
            children = [_history_dict(tree, c, depth + 1, max_depth) for c in tree.a_children[a].values()]
        node["actions"].append(
            {"action": jsonable(tree.a_action[a]), "n": tree.a_visits[a], "q": tree.a_value[a], "children": children}
        )
    return node


def _finite(node: dict) -> dict:
    """A copy of a :meth:`TreeView.to_dict` tree whose non-finite q values are strings (JSON has no inf)."""
    out = dict(node)
    out["actions"] = [{**a, "q": jsonable(a["q"]), "children": [_finite(c) for c in a["children"]]}
                      for a in node["actions"]]
    return out


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def to_dot(tree_dict: dict) -> str:
    """DOT text of a tree given as :meth:`TreeView.to_dict` returns it."""
    lines = ["digraph search_tree {", "  node [fontname=Helvetica];"]
    counter = [0]

    def history(node: dict) -> str:
        name = f"h{node['id']}"
        visits = _quote(f"N={node['visits']}")
        lines.append(f"  {name} [shape=ellipse, label={visits}];")
        for action in node["actions"]:
            counter[0] += 1
            a_name = f"a{counter[0]}"
            label = f"{action['action']}\nn={action['n']} q={action['q']:.3g}"
            lines.append(f"  {a_name} [shape=box, label={_quote(label)}];")
            lines.append(f"  {name} -> {a_name};")
            for child in action["children"]:
                child_name = history(child)
                lines.append(f"  {a_name} -> {child_name} [label={_quote(str(child['observation']))}];")
        return name

    history(tree_dict)
    lines.append("}")
    return "\n".join(lines)
