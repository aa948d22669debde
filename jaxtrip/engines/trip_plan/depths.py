"""The bit depths of a trip plan and each depth's well: the depth bins from the base config's
bit depth up to the surface (:func:`depth_bins`), simulated at both ends (:func:`bin_ends`;
the casing shoe is always an end, :func:`with_shoe`), and each depth's well
(:func:`depth_wells`): the remaining string, the casing above the shoe and the static cell
counts that keep each depth's cells near ``plan.cell_length``, shared by runs of depths."""
from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class DepthBin:
    """One bin of the trip, from ``depth`` (m, its deepest point, where the bin's stands start)
    up to ``top`` (the next simulated depth, or the surface for the last bin); ``stands`` =
    (depth - top) / stand length. Both ends are simulated depths (the top shared with the next
    bin) except the last bin's surface end (:func:`bin_ends`)."""

    depth: float
    top: float
    stands: float

    @property
    def length(self) -> float:
        return self.depth - self.top


def depth_bins(depths, stand_length: float) -> tuple[DepthBin, ...]:
    """The bins of the descending bit ``depths``: each from its depth up to the next one, the
    last up to the surface."""
    ds = sorted((float(d) for d in depths), reverse=True)
    tops = ds[1:] + [0.0]
    return tuple(DepthBin(depth=d, top=t, stands=(d - t) / float(stand_length)) for d, t in zip(ds, tops))


def bin_ends(bins) -> tuple[tuple[float, ...], ...]:
    """The simulated ends of each of the descending ``bins``: ``(depth, top)``, the top being
    the next bin's depth (N bins share N simulated depths, not 2N), and ``(depth,)`` for the
    last bin, whose top is the surface: the string grid needs the BHA plus two pipe cells, so
    the stands above the shallowest simulated depth take its speed (there the bit is above the
    shoe or in an open hole from the surface, and the string's swab and swings shrink with it)."""
    bins = tuple(bins)
    last = ((bins[-1].depth,),) if bins else ()
    return tuple((b.depth, nxt.depth) for b, nxt in zip(bins, bins[1:])) + last


def with_shoe(depths, shoe_depth: float, shallowest: float) -> tuple[float, ...]:
    """The descending ``depths`` with the casing shoe added as a bin end when it lies inside a
    bin (below the shallowest simulable depth ``shallowest``, above the deepest depth, not
    already a depth to 1 mm): there the window is the smallest of the bin and the bit's swab
    the largest of the cased part, so a bin with the shoe inside could pass a speed at both
    ends that fails at the shoe."""
    ds = sorted((float(d) for d in depths), reverse=True)
    x = float(shoe_depth)
    if x > 0 and float(shallowest) <= x < ds[0] and not any(abs(d - x) < 1e-3 for d in ds):
        ds = sorted(ds + [round(x, 6)], reverse=True)
    return tuple(ds)


def stepped_depths(d0: float, step: float, shallowest: float) -> tuple[float, ...]:
    """``d0, d0 - step, ...`` down to ``shallowest`` (inclusive, to 1 mm)."""
    n = int(math.floor((d0 - shallowest) / step + 1e-9))
    return tuple(round(d0 - k * step, 6) for k in range(n + 1))


def shallowest_depth(l_bha: float, cell_length: float) -> float:
    """The shallowest bit depth the string grid takes: the BHA plus two pipe cells."""
    return float(l_bha) + 2.0 * float(cell_length)


def _counts(depths, td: float, l_bha: float, cell_length: float) -> tuple[int, int]:
    """(pipe cells, below-bit cells) shared by ``depths``: pipe cells of at least
    ``cell_length`` in the shortest string (at least two), below-bit cells of at most
    ``cell_length`` in the longest hole below the bit (at least one)."""
    n_p = max(2, int(math.floor((min(depths) - l_bha) / cell_length + 1e-9)))
    n_bb = max(1, int(math.floor((td - min(depths)) / cell_length + 1e-9)))
    return n_p, n_bb


def _shareable(depths, td: float, l_bha: float, cell_length: float, min_bb_cell: float) -> bool:
    """Whether ``depths`` can share one cell count: every string's pipe cells at most twice
    ``cell_length``, every below-bit cell at least ``min_bb_cell`` (its CFL length), and no
    hole below the bit longer than two cells lumped into one volume."""
    n_p, n_bb = _counts(depths, td, l_bha, cell_length)
    if (max(depths) - l_bha) / n_p > 2.0 * cell_length * (1 + 1e-9):
        return False
    holes = [td - d for d in depths]
    if n_bb == 1:
        return max(holes) < 2.0 * cell_length
    return min(holes) / n_bb >= min_bb_cell


def depth_groups(depths, td: float, l_bha: float, cell_length: float, min_bb_cell: float) -> list[list[float]]:
    """The descending ``depths`` in runs that share their static cell counts (one compiled
    program each): greedily from the deepest, a depth joins the run above it while
    :func:`_shareable` holds."""
    groups: list[list[float]] = []
    for d in sorted(depths, reverse=True):
        if groups and _shareable(groups[-1] + [d], td, l_bha, cell_length, min_bb_cell):
            groups[-1].append(d)
        else:
            groups.append([d])
    return groups


def cased_shoe(depth: float, l_bha: float, shoe_depth: float) -> float:
    """The model's shoe ``well.shoe_depth`` for the bit at ``depth``: the casing shoe, capped at
    the BHA top ``depth - l_bha`` (the model's casing lines the pipe annulus only: with the bit
    less than a BHA length below the shoe, or above it, the BHA's annulus and the hole below
    the bit keep the open hole's area ``well.A_w``)."""
    return min(float(shoe_depth), float(depth) - float(l_bha))


def depth_wells(depths, td: float, l_bha: float, n_bha_cells: int, cell_length: float,
                min_bb_cell: float, shoe_depth: float = 0.0) -> tuple[dict, ...]:
    """The parameters that put the bit at each of the descending ``depths`` in a well of total
    depth ``td``: the remaining string, ``well.L_d = depth`` long (the BHA and ``depth -
    l_bha`` of pipe: its mass, weight and hook load are those of the string still in the hole,
    every stand pulled since TD off), the hole below the bit ``well.L_bb = td - depth``
    (traced), with a casing (``shoe_depth`` > 0) its shoe ``well.shoe_depth``
    (:func:`cased_shoe`, traced; the caller switches ``well.casing`` on), and the static counts
    ``sim.n_cells`` (the pipe cells, the shoulder and ``n_bha_cells`` BHA cells) and
    ``sim.n_bb_cells``, shared within each of the :func:`depth_groups`: pipe cells between
    ``cell_length`` and twice it, below-bit cells between their CFL length ``min_bb_cell`` and
    ``cell_length`` (one lumped volume when the hole below the bit is shorter than two cells)."""
    out = {}
    for grp in depth_groups(depths, td, l_bha, cell_length, min_bb_cell):
        n_p, n_bb = _counts(grp, td, l_bha, cell_length)
        for d in grp:
            out[d] = {"well.L_d": float(d), "well.L_bb": float(td - d), "sim.n_cells": n_p + 1 + int(n_bha_cells),
                      "sim.n_bb_cells": n_bb}
            if shoe_depth > 0:
                out[d]["well.shoe_depth"] = cased_shoe(d, l_bha, shoe_depth)
    return tuple(out[d] for d in sorted(depths, reverse=True))
