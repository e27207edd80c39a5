"""The demonstration store: one chunked HDF5 file per episode plus a ``manifest.json``; an in-RAM loader.

Layout of a store folder::

    manifest.json            {"store_format", "collection": <the collection config>, "targets": TargetConfig}
    episodes/<id>.h5         per-step datasets (see STEP_FIELDS and TARGET_FIELDS), attrs id/category/meta

An episode file is written under a temporary name and renamed when complete, so a killed collection
leaves no half episode and :meth:`EpisodeWriter.completed_ids` tells a resumed run what to skip.
Training reads the whole store into RAM (maps float16, the rest float32): per-record reads from chunked
HDF5 are ~100x slower than the trainer needs (specs/learning.md section 7).

Category labels are stored for the class-stratified split and held-out-class experiments; they never
enter :class:`DemoArrays`, so no policy input can carry them. Only numpy and h5py: no torch here.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, MissingDependencyError, ResultsDirError
from ..observation import ACTION_DIM, CUE_DIM, HISTORY_DIM, HISTORY_LEN, POLICY_GRID, STATE_DIM
from .targets import TargetConfig, stage1_targets

STORE_FORMAT = 2  # 2: the 27-entry state (depth-target entries); 1 held 24 entries
MAP_FIELDS = ("depth", "tactile_left", "tactile_right")
STEP_FIELDS: dict[str, tuple[int, ...]] = {
    "depth": POLICY_GRID, "tactile_left": POLICY_GRID, "tactile_right": POLICY_GRID,
    "state": (STATE_DIM,), "history": (HISTORY_LEN, HISTORY_DIM), "cue": (CUE_DIM,), "action": (ACTION_DIM,),
    "area_left_px": (), "area_right_px": (), "peak_left_m": (), "peak_right_m": (),
    "soft_ready": (), "strict_ready": (),
}
TARGET_FIELDS = ("action_chunk", "reg", "ready")
_ID_RE = re.compile(r"^[A-Za-z0-9_.\-]{1,128}$")


def _h5py():
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - h5py is in the dev and data extras
        raise MissingDependencyError("h5py", "data", "The demonstration store") from exc
    return h5py


def validate_arrays(arrays: dict[str, np.ndarray]) -> int:
    """Check every per-step field is present with shape (N, ...) and finite; returns N."""
    n = None
    for key, tail in STEP_FIELDS.items():
        if key not in arrays:
            raise InvalidInputError(f"arrays[{key!r}]", "missing", f"an array of shape (N, {tail})")
        a = np.asarray(arrays[key])
        n = a.shape[0] if n is None and a.ndim > 0 else n
        if a.shape != (n, *tail) or n < 1:
            raise InvalidInputError(f"arrays[{key!r}]", a.shape, f"shape ({n}, *{tail}) with N >= 1")
        if not np.all(np.isfinite(a)) and key != "cue":  # NaN cue entries mean "not available"
            raise InvalidInputError(f"arrays[{key!r}]", "non-finite values", "finite numbers")
    return int(n)


def episode_records(arrays: dict[str, np.ndarray], meta: dict, config: TargetConfig) -> dict[str, np.ndarray]:
    """The stored record of one episode: the per-step fields plus the Stage I targets and chunks."""
    validate_arrays(arrays)
    if "post_close_ready" not in meta:
        raise InvalidInputError("meta['post_close_ready']", "missing", "a bool")
    t = stage1_targets(
        area_left_px=arrays["area_left_px"], area_right_px=arrays["area_right_px"],
        peak_left_m=arrays["peak_left_m"], peak_right_m=arrays["peak_right_m"],
        soft_ready=arrays["soft_ready"], strict_ready=arrays["strict_ready"], action=arrays["action"],
        post_close_ready=bool(meta["post_close_ready"]), config=config,
    )
    out = {k: np.asarray(v, dtype=np.float16 if k in MAP_FIELDS else np.float32) for k, v in arrays.items()
           if k in STEP_FIELDS}
    out.update(action_chunk=t.action_chunk, reg=t.reg, ready=t.ready)
    return out


class EpisodeWriter:
    """Append-only, resumable writer of a demonstration store at ``path``.

    ``manifest`` is the collection config (JSON-serialisable). Re-opening a store written with another
    collection config or target config raises :class:`ResultsDirError` rather than mixing data sets.
    """

    def __init__(self, path: str | os.PathLike[str], manifest: dict, targets: TargetConfig | None = None,
                 clean_stale: bool = True) -> None:
        self.path = Path(path)
        self.targets = targets or TargetConfig()
        self._episodes = self.path / "episodes"
        self._episodes.mkdir(parents=True, exist_ok=True)
        record = {"store_format": STORE_FORMAT, "collection": manifest, "targets": asdict(self.targets)}
        try:
            record = json.loads(json.dumps(record))
        except TypeError as exc:
            raise InvalidInputError("manifest", type(manifest).__name__, "a JSON-serialisable dict") from exc
        man_path = self.path / "manifest.json"
        if man_path.exists():
            existing = json.loads(man_path.read_text())
            if existing != record:
                raise ResultsDirError(f"{self.path} holds demonstrations from another collection/target config; "
                                      "use a new folder or the same config")
        else:
            man_path.write_text(json.dumps(record, indent=2, sort_keys=True))
        if clean_stale:  # half-written episodes of a killed run (concurrent writers pass False)
            for stale in self._episodes.glob("*.tmp"):
                stale.unlink()

    def completed_ids(self) -> set[str]:
        """Ids of episodes fully written to the store."""
        return {p.name[:-3] for p in self._episodes.glob("*.h5")}

    def write_episode(self, episode_id: str, category: str, arrays: dict[str, np.ndarray], meta: dict) -> Path:
        """Validate, compute targets and write one episode atomically; returns its file."""
        if not isinstance(episode_id, str) or not _ID_RE.match(episode_id):
            raise InvalidInputError("episode_id", episode_id, "1-128 characters of [A-Za-z0-9_.-]")
        if episode_id in self.completed_ids():
            raise InvalidInputError("episode_id", episode_id, "an id not yet in the store")
        records = episode_records(arrays, meta, self.targets)
        try:
            meta_json = json.dumps(meta)
        except TypeError as exc:
            raise InvalidInputError("meta", type(meta).__name__, "a JSON-serialisable dict") from exc
        h5py = _h5py()
        final = self._episodes / f"{episode_id}.h5"
        tmp = final.with_suffix(".h5.tmp")
        n = records["action"].shape[0]
        with h5py.File(tmp, "w") as f:
            for key, arr in records.items():
                chunk = (min(n, 64), *arr.shape[1:])
                comp = "lzf" if key in MAP_FIELDS else None  # maps are mostly zeros; lzf is cheap to decode
                f.create_dataset(key, data=arr, chunks=chunk, compression=comp, shuffle=comp is not None)
            f.attrs.update(episode_id=episode_id, category=str(category), n_steps=n, meta=meta_json)
        os.replace(tmp, final)
        return final


@dataclass
class DemoArrays:
    """Every record of a store, concatenated in episode order (maps float16 metres, others float32)."""

    depth: np.ndarray  # (R, 64, 64)
    tactile_left: np.ndarray  # (R, 64, 64)
    tactile_right: np.ndarray  # (R, 64, 64)
    state: np.ndarray  # (R, STATE_DIM)
    history: np.ndarray  # (R, 3, 12)
    cue: np.ndarray  # (R, 8), NaN where unavailable
    action: np.ndarray  # (R, 4)
    action_chunk: np.ndarray  # (R, H, 4)
    reg: np.ndarray  # (R, 5)
    ready: np.ndarray  # (R, 3)

    def __len__(self) -> int:
        return int(self.action.shape[0])


ARRAY_FIELDS = tuple(DemoArrays.__dataclass_fields__)


@dataclass(frozen=True)
class EpisodeInfo:
    episode_id: str
    category: str
    start: int  # first record index in DemoArrays
    n_steps: int
    meta: dict = field(default_factory=dict)


@dataclass
class DemoDataset:
    """A whole store in RAM with a class-stratified train/validation split by trajectory."""

    arrays: DemoArrays
    episodes: list[EpisodeInfo]
    train_idx: np.ndarray  # record indices
    val_idx: np.ndarray
    manifest: dict

    @property
    def horizon(self) -> int:
        return int(self.arrays.action_chunk.shape[1])

    def split_ids(self, split: str) -> list[str]:
        idx = set(self.train_idx.tolist() if split == "train" else self.val_idx.tolist())
        return [e.episode_id for e in self.episodes if e.start in idx]


def stratified_split(episodes: list[EpisodeInfo], n_val_per_class: int, seed: int) -> tuple[set[str], set[str]]:
    """Per category: shuffle its episodes (seeded) and hold out ``n_val_per_class`` (at most count - 1)."""
    rng = np.random.default_rng(seed)
    by_class: dict[str, list[str]] = {}
    for e in episodes:
        by_class.setdefault(e.category, []).append(e.episode_id)
    train, val = set(), set()
    for cat in sorted(by_class):
        ids = sorted(by_class[cat])
        rng.shuffle(ids)
        k = min(n_val_per_class, len(ids) - 1)
        val.update(ids[:k])
        train.update(ids[k:])
    return train, val


def _split(arrays: DemoArrays, infos: list[EpisodeInfo], manifest: dict, n_val_per_class: int,
           split_seed: int) -> DemoDataset:
    train_ids, val_ids = stratified_split(infos, n_val_per_class, split_seed)

    def idx(ids: set[str]) -> np.ndarray:
        parts = [np.arange(e.start, e.start + e.n_steps) for e in infos if e.episode_id in ids]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)

    return DemoDataset(arrays, infos, idx(train_ids), idx(val_ids), manifest)


def assemble(episodes: list[tuple[str, str, dict[str, np.ndarray], dict]], manifest: dict,
             n_val_per_class: int = 2, split_seed: int = 0) -> DemoDataset:
    """Build a :class:`DemoDataset` in RAM from ``(id, category, records, meta)`` tuples, records as from
    :func:`episode_records` (used for synthetic sets; :func:`load_dataset` reads a store)."""
    if not episodes:
        raise InvalidInputError("episodes", 0, "at least one episode")
    total = sum(int(r["action"].shape[0]) for _, _, r, _ in episodes)
    first = episodes[0][2]
    buf = {k: np.empty((total, *first[k].shape[1:]), dtype=first[k].dtype) for k in ARRAY_FIELDS}
    infos, start = [], 0
    for eid, cat, rec, meta in episodes:
        n = int(rec["action"].shape[0])
        for k in ARRAY_FIELDS:
            buf[k][start:start + n] = rec[k]
        infos.append(EpisodeInfo(eid, cat, start, n, meta))
        start += n
    return _split(DemoArrays(**buf), infos, manifest, n_val_per_class, split_seed)


def load_dataset(path: str | os.PathLike[str], n_val_per_class: int = 2, split_seed: int = 0,
                 exclude_classes: tuple[str, ...] | list[str] = ()) -> DemoDataset:
    """Read a whole store into RAM; episodes of ``exclude_classes`` are left out entirely.

    Two passes (headers, then data straight into preallocated arrays) keep peak memory at one copy.
    """
    root = Path(path)
    man_path = root / "manifest.json"
    if not man_path.is_file():
        raise InvalidInputError("data_dir", str(root), "a demonstration store folder with a manifest.json")
    manifest = json.loads(man_path.read_text())
    if manifest.get("store_format") != STORE_FORMAT:
        raise InvalidInputError("store_format", manifest.get("store_format"),
                                f"{STORE_FORMAT} (older stores lack state entries the policy reads: re-collect)")
    h5py, excluded = _h5py(), set(exclude_classes)
    files, infos, start, spec = [], [], 0, None
    for file in sorted((root / "episodes").glob("*.h5")):
        with h5py.File(file, "r") as f:
            cat = str(f.attrs["category"])
            if cat in excluded:
                continue
            n = int(f.attrs["n_steps"])
            spec = spec or {k: (f[k].shape[1:], f[k].dtype) for k in ARRAY_FIELDS}
            infos.append(EpisodeInfo(str(f.attrs["episode_id"]), cat, start, n, json.loads(f.attrs["meta"])))
            files.append(file)
            start += n
    if not infos:
        raise InvalidInputError("data_dir", str(root), "a store with at least one episode outside exclude_classes")
    buf = {k: np.empty((start, *shape), dtype=dt) for k, (shape, dt) in spec.items()}
    for file, info in zip(files, infos):
        with h5py.File(file, "r") as f:
            for k in ARRAY_FIELDS:
                buf[k][info.start:info.start + info.n_steps] = f[k][()]
    return _split(DemoArrays(**buf), infos, manifest, n_val_per_class, split_seed)
