"""The fingerprint of a sweep plan: the sha256 of its JSON description, streamed block by block
(the run's identity, stored with its chunks so that ``--resume`` refuses a changed sweep)."""
from __future__ import annotations

import hashlib
import json
import re
from typing import Any

import numpy as np

from .columns import _RAW

_FP_BLOCK = 1 << 16
_FP_SLOT = re.compile(r'"\\u0000jaxtrip-slot-(\d+)\\u0000"')


def _json_list(blocks) -> Any:
    """Pieces of ``json.dumps(list)`` for a list given as blocks (lists of JSON scalars):
    ``[a, b, c]`` with json's separators, block by block."""
    yield "["
    first = True
    for block in blocks:
        if not block:
            continue
        body = json.dumps(block)[1:-1]
        yield body if first else ", " + body
        first = False
    yield "]"


def _params_doc(params) -> dict:
    """``params_to_dict``, with a reference file's text in place of its path, so ``--resume``
    refuses a sweep whose reference file changed."""
    from ...config import params_to_dict
    from ...config.reference_input import reference_identity

    d = params_to_dict(params)
    ident = reference_identity(params)
    if ident is not None:
        d["trip"]["reference_file"] = {"path": str(ident[0]), "text": ident[1]}
    return d


def _fingerprint(plan: Any) -> str:
    """sha256 of the JSON description of ``plan`` (a :class:`~jaxtrip.engines.sweep.plan.SweepPlan`,
    read through its attributes only, so this module imports nothing of the plan's): the grid
    column by column, the axes, each group's parameters and scenario indices, twin, chi gammas,
    chunk size, lanes and the outputs. It is the run's identity, stored with its chunks so that
    ``--resume`` refuses a changed sweep.

    The text is exactly ``json.dumps(doc, sort_keys=True, default=str)`` of that document (the
    form of earlier versions, so the fingerprints of existing runs stay valid), but streamed
    into the hash: the grid's columns and the groups' indices are written block by block
    where the document holds a placeholder, so the grid is never built for it."""
    from ..._version import __version__
    from ...io import to_jsonable

    index = plan.index
    slots: list = []

    def slot(blocks) -> str:
        slots.append(blocks)
        return f"\x00jaxtrip-slot-{len(slots) - 1}\x00"

    def column(c: str):
        for a in range(0, index.n, _FP_BLOCK):
            vals = index.column(c, np.arange(a, min(a + _FP_BLOCK, index.n), dtype=np.int64))
            yield to_jsonable(vals.tolist() if isinstance(vals, np.ndarray) else list(vals.tolist()))

    def rows(g):
        for a in range(0, g.n, _FP_BLOCK):
            yield g.rows_slice(a, min(a + _FP_BLOCK, g.n)).tolist()

    doc = {
        "jaxtrip": __version__,
        "grid": {c: slot(column(c)) for c in index.columns},
        "axes": [(a.column, a.key) for a in plan.axes],
        "groups": [{"params": _params_doc(g.params), "rows": slot(rows(g))} for g in plan.groups],
        "twin": plan.twin, "chi_gammas": list(plan.chi_gammas), "chunk_size": plan.chunk_size,
        "lanes": plan.lanes, "outputs": list(_RAW),
    }
    text = json.dumps(doc, sort_keys=True, default=str)
    h = hashlib.sha256()
    for i, part in enumerate(_FP_SLOT.split(text)):
        if i % 2 == 0:
            h.update(part.encode())
        else:
            for piece in _json_list(slots[int(part)]):
                h.update(piece.encode())
    return h.hexdigest()
