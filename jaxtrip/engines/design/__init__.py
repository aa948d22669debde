"""Gradient design of the tripping reference (issue 15, ``jaxtrip design``): a spline reference
(:mod:`jaxtrip.model.reference_family`) optimised through the closed loop over a batch of sea
states x seeds, scored over the sigmoid's fixed window. :mod:`.spec` (the [design] table),
:mod:`.designer` (transform, loss, jitted step, loop), :mod:`.heldout` (the held-out evaluation of
sigmoid, ZV, ZVD and the designs), :mod:`.run` (one fit per Hs band, evaluation, outputs)."""
from __future__ import annotations

from .designer import (DesignBox, Designer, design_terms, fixed_window, make_box, make_design_loss,
                       optimise_design, window_penalty)
from .heldout import DESIGNS, baseline_references, evaluate_heldout, summarise
from .run import run_design
from .spec import DESIGN_KEYS, TABLE, DesignSpec, parse_design

__all__ = ["DESIGNS", "baseline_references", "evaluate_heldout", "summarise", "DesignBox", "Designer", "DesignSpec", "DESIGN_KEYS", "TABLE", "design_terms", "fixed_window", "make_box",
           "make_design_loss", "optimise_design", "parse_design", "run_design", "window_penalty"]
