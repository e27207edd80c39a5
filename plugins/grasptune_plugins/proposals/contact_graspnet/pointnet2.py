"""Pure-PyTorch PointNet++ pieces used by the Contact-GraspNet port (no torch_geometric, no torch_cluster).

The rules are the deterministic ones of ``shared/specs/contact-graspnet-port.md`` sections 3.3, 3.6 and 7,
which produced the reference fixture:

* farthest-point sampling starts at index 0, keeps float64 squared distances, and breaks ties toward the
  lowest index;
* the ball query keeps sources with float64 distance <= r, capped at the 64 **lowest source indices**, and
  then adds PyG ``PointNetConv``'s self-loop quirk (centre ``i`` also receives source row ``i``);
* kNN interpolation uses k = 3 and weights ``1 / max(d^2, 1e-16)`` from float32 coordinate differences.

All point arrays are ``(n, 3)`` float32 tensors in metres; index tensors are int64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

MAX_NEIGHBOURS = 64
# The ball query compares every centre with every source only when that is cheap; larger problems bin the
# centres into cubes of side r_max and compare each cube's centres with the sources in its box grown by r_max.
_DENSE_PAIRS = 1 << 22
# Box margin as a fraction of r_max: a source with float64 d2 <= r^2 has |dx| <= r up to rounding.
_BOX_SLACK = 1e-6


@dataclass(frozen=True)
class Edges:
    """Neighbour edges ``source -> centre`` as two ``(E,)`` int64 tensors, centre-major."""

    centre: torch.Tensor
    source: torch.Tensor


def farthest_point_sample(points: torch.Tensor, count: int) -> torch.Tensor:
    """Indices ``(count,)`` of ``points`` ``(n, 3)`` in pick order, starting at index 0 (spec section 7).

    Runs in NumPy: the loop is ``count`` steps of a few element-wise passes, where NumPy's per-call cost
    is a fraction of torch's. The arithmetic is the spec's, IEEE float64 element by element: separate
    multiplies and adds (no fused multiply-add) in x, y, z order, so the picks equal any other faithful
    implementation bit for bit.
    """
    n = points.shape[0]
    if not 0 < count <= n:
        raise ValueError(f"cannot sample {count} of {n} points")
    pts = points.detach().cpu().numpy().astype(np.float64)
    x, y, z = (np.ascontiguousarray(pts[:, i]) for i in range(3))
    nearest_d2 = np.full(n, np.inf)
    d2, term = np.empty(n), np.empty(n)
    picks = np.empty(count, dtype=np.int64)
    last = 0
    for k in range(count):
        picks[k] = last
        np.subtract(x, x[last], out=d2)
        np.multiply(d2, d2, out=d2)
        for axis in (y, z):
            np.subtract(axis, axis[last], out=term)
            np.multiply(term, term, out=term)
            np.add(d2, term, out=d2)
        np.minimum(nearest_d2, d2, out=nearest_d2)
        # argmax returns the first maximal index: the lowest-index tie rule.
        last = int(nearest_d2.argmax())
    return torch.from_numpy(picks)


def _first_per_centre(rows: torch.Tensor, cols: torch.Tensor, num_rows: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Keep the first ``MAX_NEIGHBOURS`` pairs of every row; pairs are row-major and ascending within a row."""
    counts = torch.bincount(rows, minlength=num_rows)
    first = torch.cumsum(counts, dim=0) - counts
    keep = (torch.arange(rows.shape[0]) - first[rows]) < MAX_NEIGHBOURS
    return rows[keep], cols[keep]


def _centre_groups(centres64: torch.Tensor, cell_m: float) -> list[torch.Tensor]:
    """Centre indices binned into cubes of side ``cell_m`` (ascending within each bin), or one bin of all."""
    n = centres64.shape[0]
    if cell_m <= 0.0:
        return [torch.arange(n)]
    cell = torch.floor((centres64 - centres64.min(dim=0).values) / cell_m).to(torch.int64)
    dims = cell.max(dim=0).values + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    order = torch.argsort(key, stable=True)
    _, counts = torch.unique_consecutive(key[order], return_counts=True)
    return list(torch.split(order, counts.tolist()))


def ball_query(sources: torch.Tensor, centres: torch.Tensor, radii_m: tuple[float, ...]) -> list[Edges]:
    """Per radius, edges to the (at most 64) lowest source indices with float64 distance <= r.

    The float64 squared distance ``(dx^2 + dy^2) + dz^2`` decides, for every pair that can be inside
    ``r_max``: those whose source lies in the bounding box, grown by ``r_max``, of the centre's bin
    (:func:`_centre_groups`; one bin of all centres for small problems). Every centre is itself a source,
    so each centre gets at least one edge.
    """
    src64, ctr64 = sources.to(torch.float64), centres.to(torch.float64)
    r_max = max(radii_m)
    dense = sources.shape[0] * centres.shape[0] <= _DENSE_PAIRS
    reach = r_max * (1.0 + _BOX_SLACK)
    x_sorted, x_order = torch.sort(src64[:, 0])  # each bin's box is then one x-slice plus a y/z mask
    yz_sorted = src64[x_order, 1:]
    src_axes = src64.T.contiguous()
    per_radius: list[list[tuple[torch.Tensor, torch.Tensor]]] = [[] for _ in radii_m]
    for members in _centre_groups(ctr64, 0.0 if dense else r_max):
        c = ctr64[members]
        lo, hi = c.min(dim=0).values - reach, c.max(dim=0).values + reach
        a = int(torch.searchsorted(x_sorted, lo[0], right=False))
        b = int(torch.searchsorted(x_sorted, hi[0], right=True))
        in_box = ((yz_sorted[a:b] >= lo[1:]) & (yz_sorted[a:b] <= hi[1:])).all(dim=1)
        near = torch.sort(x_order[a:b][in_box]).values  # ascending source index
        s = src_axes[:, near]
        d2 = (s[0][None] - c[:, 0:1]).square_()
        d2 += (s[1][None] - c[:, 1:2]).square_()
        d2 += (s[2][None] - c[:, 2:3]).square_()
        # nonzero() is row-major, so the sources of each centre come in ascending index order.
        rows, cols = torch.nonzero(d2 <= r_max * r_max, as_tuple=True)
        pair_d2 = d2[rows, cols]
        for k, radius in enumerate(radii_m):
            inside = pair_d2 <= radius * radius
            r, j = _first_per_centre(rows[inside], cols[inside], c.shape[0])
            per_radius[k].append((members[r], near[j]))
    out = []
    for parts in per_radius:
        centre, source = torch.cat([r for r, _ in parts]), torch.cat([j for _, j in parts])
        order = torch.argsort(centre, stable=True)  # bins -> centre-major, sources stay ascending
        out.append(Edges(centre[order], source[order]))
    return out


def add_self_loops(edges: Edges, num_centres: int) -> Edges:
    """Append edge (source row i -> centre i) for every centre: PyG ``PointNetConv``'s quirk (section 3.3).

    A duplicate of an existing edge is harmless because the aggregation is a max.
    """
    loops = torch.arange(num_centres, dtype=torch.int64)
    return Edges(torch.cat([edges.centre, loops]), torch.cat([edges.source, loops]))


def knn_interpolate(features: torch.Tensor, coarse: torch.Tensor, targets: torch.Tensor, k: int = 3) -> torch.Tensor:
    """Inverse-squared-distance interpolation of ``features`` ``(m, C)`` at ``coarse`` onto ``targets`` ``(t, 3)``."""
    diff = targets[:, None, :] - coarse[None, :, :]
    d2 = (diff * diff).sum(dim=-1)
    nearest_d2, nearest = torch.topk(d2, k, dim=1, largest=False, sorted=True)
    weights = 1.0 / torch.clamp(nearest_d2, min=1e-16)
    weighted = (features[nearest] * weights[..., None]).sum(dim=1)
    return weighted / weights.sum(dim=1, keepdim=True)


def mlp(widths: list[int]) -> nn.Sequential:
    """MLP(c0 -> ... -> cL) of blocks ``[Linear, ReLU, BatchNorm1d]``: BN after the ReLU, in every block."""
    blocks = [
        nn.Sequential(nn.Linear(c_in, c_out), nn.ReLU(), nn.BatchNorm1d(c_out))
        for c_in, c_out in zip(widths[:-1], widths[1:])
    ]
    return nn.Sequential(*blocks)


class PointConv(nn.Module):
    """PyG ``PointNetConv`` equivalent: max over edges of ``local_nn([x_j || pos_j - pos_i])``.

    In eval mode the edges are processed in blocks of about :data:`CHUNK_EDGES` consecutive centres, so
    each block's activations stay in cache, and the last block's ReLU and BatchNorm run after the max
    (:func:`_pooled_last_block`). Every row sees the same kernels on the same values as the plain edge-wise
    formulation (kept for training mode), so the output is the same bit for bit
    (``tests/plugins/proposals/test_contact_graspnet_network.py`` checks both on random data).
    """

    def __init__(self, widths: list[int]) -> None:
        super().__init__()
        self.local_nn = mlp(widths)

    def forward(
        self, features: torch.Tensor | None, sources: torch.Tensor, centres: torch.Tensor, edges: Edges
    ) -> torch.Tensor:
        """``features`` ``(n, F)`` or None, on ``sources`` ``(n, 3)``; returns ``(m, out)`` on ``centres``.

        ``edges`` are centre-major, optionally followed by one self loop per centre (:func:`add_self_loops`).
        """
        m = centres.shape[0]
        if self.training:  # batch statistics: BatchNorm must see every edge at once
            out = self.local_nn(_messages(features, sources, centres, edges))
            return _max_per_centre(out, edges.centre, m)
        *hidden, (linear, _, norm) = self.local_nn
        pooled = None
        for c0, c1, rows in _centre_blocks(edges, m):
            block = Edges(edges.centre[rows], edges.source[rows])
            x = _messages(features, sources, centres, block)
            for lin, _, bn in hidden:
                x = bn(torch.relu_(lin(x)))
            part = _pooled_last_block(x, linear, norm, block.centre - c0, c1 - c0)
            if pooled is None:
                pooled = torch.empty((m, part.shape[1]), dtype=part.dtype)
            pooled[c0:c1] = part
        return pooled


# Edges per eval-mode block of PointConv: 4096 x 128 float32 activations (2 MB) stay in cache; 2048-8192
# measured fastest on the development box (one thread), 8x fewer rows per pass than one block per scale.
CHUNK_EDGES = 4096


def _centre_blocks(edges: Edges, num_centres: int):
    """``(c0, c1, rows)``: the edge rows of centres ``c0 .. c1 - 1``, their self loops last, block by block."""
    total = edges.centre.shape[0]
    if total <= 2 * CHUNK_EDGES:
        yield 0, num_centres, torch.arange(total)
        return
    # A trailing run of exactly one loop per centre (add_self_loops) belongs to each centre's block too.
    looped = total > num_centres and torch.equal(edges.centre[total - num_centres:], torch.arange(num_centres))
    main = total - num_centres if looped else total
    ends = torch.cumsum(torch.bincount(edges.centre[:main], minlength=num_centres), dim=0).tolist()
    starts = [0, *ends]
    per_block = max(1, CHUNK_EDGES * num_centres // max(main, 1))
    for c0 in range(0, num_centres, per_block):
        c1 = min(num_centres, c0 + per_block)
        rows = torch.arange(starts[c0], starts[c1])
        yield c0, c1, torch.cat([rows, main + torch.arange(c0, c1)]) if looped else rows


def _messages(features: torch.Tensor | None, sources: torch.Tensor, centres: torch.Tensor,
              edges: Edges) -> torch.Tensor:
    """``[x_j || pos_j - pos_i]`` per edge (just the offset without features)."""
    if features is None:
        return sources[edges.source] - centres[edges.centre]
    # One gather of [x_j || pos_j], then pos_j - pos_i in place: the same float32 values as
    # cat([x[src], pos[src] - pos[ctr]]) without two intermediate copies.
    message = torch.cat([features, sources], dim=1)[edges.source]
    message[:, features.shape[1]:] -= centres[edges.centre]
    return message


def _max_per_centre(values: torch.Tensor, centre: torch.Tensor, num_centres: int) -> torch.Tensor:
    index = centre[:, None].expand_as(values)
    pooled = torch.empty((num_centres, values.shape[1]), dtype=values.dtype)
    return pooled.scatter_reduce_(0, index, values, reduce="amax", include_self=False)


def _pooled_last_block(x: torch.Tensor, linear: nn.Linear, norm: nn.BatchNorm1d, centre: torch.Tensor,
                       num_centres: int) -> torch.Tensor:
    """``max_edges(BN(ReLU(linear(x))))`` with ReLU and BN applied after the max, to one row per centre.

    Exact, not approximate: ReLU and an eval-mode BatchNorm channel are monotone element-wise maps, so they
    commute with the max (BN channels with a negative scale turn it into a min, taken as ``-max(-v)`` by
    negating those output rows of the linear layer, which IEEE rounding reproduces exactly). The kernels
    are the same ones on fewer rows. Every centre needs at least one edge.
    """
    sign = torch.where(norm.weight < 0, -1.0, 1.0).to(linear.weight.dtype)
    out = torch.nn.functional.linear(x, linear.weight * sign[:, None], linear.bias * sign)
    pooled = _max_per_centre(out, centre, num_centres).mul_(sign)
    return norm(torch.relu_(pooled))


class SAScale(nn.Module):
    """One radius of a multi-scale set-abstraction level (state-dict path ``<scale>.conv.local_nn``)."""

    def __init__(self, radius_m: float, widths: list[int]) -> None:
        super().__init__()
        self.radius_m = radius_m
        self.conv = PointConv(widths)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features onto targets, concatenate ``[interpolated || skip]``, run ``nn``."""

    def __init__(self, widths: list[int]) -> None:
        super().__init__()
        self.nn = mlp(widths)

    def forward(
        self, coarse_features: torch.Tensor, coarse: torch.Tensor, targets: torch.Tensor, skip: torch.Tensor
    ) -> torch.Tensor:
        interpolated = knn_interpolate(coarse_features, coarse, targets)
        return self.nn(torch.cat([interpolated, skip], dim=1))
