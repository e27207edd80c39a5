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

import torch
from torch import nn

MAX_NEIGHBOURS = 64
# Centres per ball-query chunk: the float32 pre-filter table is (chunk, n), about 40 MB at n = 20000.
_CHUNK = 512
# Slack of the float32 pre-filter, as a fraction of the squared coordinate scale. The expansion
# |s|^2 + |c|^2 - 2 s.c is off by about 1e-7 of that scale, so 1e-5 keeps every true neighbour as a
# candidate; the exact float64 test then decides.
_PREFILTER_SLACK = 1e-5


@dataclass(frozen=True)
class Edges:
    """Neighbour edges ``source -> centre`` as two ``(E,)`` int64 tensors, centre-major."""

    centre: torch.Tensor
    source: torch.Tensor


def farthest_point_sample(points: torch.Tensor, count: int) -> torch.Tensor:
    """Indices ``(count,)`` of ``points`` ``(n, 3)`` in pick order, starting at index 0 (spec section 7)."""
    n = points.shape[0]
    if not 0 < count <= n:
        raise ValueError(f"cannot sample {count} of {n} points")
    pts = points.to(torch.float64)
    coords = [pts[:, i].contiguous() for i in range(3)]
    nearest_d2 = torch.full((n,), float("inf"), dtype=torch.float64)
    d2 = torch.empty(n, dtype=torch.float64)
    term = torch.empty(n, dtype=torch.float64)
    picks = []
    last = 0
    for _ in range(count):
        picks.append(last)
        # Separate multiplies and adds (no fused addcmul), in x, y, z order.
        torch.sub(coords[0], coords[0][last], out=d2)
        d2.mul_(d2)
        for axis in (1, 2):
            torch.sub(coords[axis], coords[axis][last], out=term)
            d2.add_(term.mul_(term))
        torch.minimum(nearest_d2, d2, out=nearest_d2)
        # torch.argmax returns the first maximal index: the lowest-index tie rule.
        last = int(torch.argmax(nearest_d2))
    return torch.tensor(picks, dtype=torch.int64)


def _first_per_centre(rows: torch.Tensor, cols: torch.Tensor, num_rows: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Keep the first ``MAX_NEIGHBOURS`` pairs of every row; pairs are row-major and ascending within a row."""
    counts = torch.bincount(rows, minlength=num_rows)
    first = torch.cumsum(counts, dim=0) - counts
    keep = (torch.arange(rows.shape[0]) - first[rows]) < MAX_NEIGHBOURS
    return rows[keep], cols[keep]


def ball_query(sources: torch.Tensor, centres: torch.Tensor, radii_m: tuple[float, ...]) -> list[Edges]:
    """Per radius, edges to the (at most 64) lowest source indices with float64 distance <= r.

    A float32 pre-filter at the largest radius finds candidates; the float64 difference test decides.
    Every centre is itself a source, so each centre gets at least one edge.
    """
    origin = centres.mean(dim=0)  # distances are translation-invariant; this keeps the pre-filter well-scaled
    src, ctr = sources - origin, centres - origin
    scale = float(torch.cat([src, ctr]).square().sum(dim=1).max())
    r_max = max(radii_m)
    bound = r_max * r_max + _PREFILTER_SLACK * max(scale, r_max * r_max)
    src_sq = src.square().sum(dim=1)
    src64, ctr64 = sources.to(torch.float64), centres.to(torch.float64)
    parts: list[list[tuple[torch.Tensor, torch.Tensor]]] = [[] for _ in radii_m]
    for start in range(0, ctr.shape[0], _CHUNK):
        c = ctr[start:start + _CHUNK]
        approx_d2 = c.square().sum(dim=1)[:, None] + src_sq[None, :] - 2.0 * (c @ src.T)
        # nonzero() is row-major, so the sources of each centre come in ascending index order.
        rows, cols = torch.nonzero(approx_d2 <= bound, as_tuple=True)
        d2 = (src64[cols] - ctr64[rows + start]).square().sum(dim=1)
        for k, radius in enumerate(radii_m):
            inside = d2 <= radius * radius
            r, s = _first_per_centre(rows[inside], cols[inside], c.shape[0])
            parts[k].append((r + start, s))
    return [Edges(torch.cat([r for r, _ in p]), torch.cat([s for _, s in p])) for p in parts]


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
    """PyG ``PointNetConv`` equivalent: max over edges of ``local_nn([x_j || pos_j - pos_i])``."""

    def __init__(self, widths: list[int]) -> None:
        super().__init__()
        self.local_nn = mlp(widths)

    def forward(
        self, features: torch.Tensor | None, sources: torch.Tensor, centres: torch.Tensor, edges: Edges
    ) -> torch.Tensor:
        """``features`` ``(n, F)`` or None, on ``sources`` ``(n, 3)``; returns ``(m, out)`` on ``centres``."""
        message = sources[edges.source] - centres[edges.centre]
        if features is not None:
            message = torch.cat([features[edges.source], message], dim=1)
        out = self.local_nn(message)
        index = edges.centre[:, None].expand_as(out)
        pooled = torch.empty((centres.shape[0], out.shape[1]), dtype=out.dtype)
        return pooled.scatter_reduce_(0, index, out, reduce="amax", include_self=False)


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
