"""Recorded trajectory datasets for identifying and evaluating the predictor: the file format and its loader.

The format lives here (not with the simulator) so that a real robot can record and load the same files;
:mod:`pingpong_env.world.dataset` fills them from the simulated world.

File format (``.npz``, ``format = "pingpong-trajectory-dataset"``, ``version = 1``): n trajectories, ragged
arrays concatenated with offsets:

- ``serve_pos``, ``serve_vel``, ``serve_spin`` (n, 3); ``serve_preset`` (n,) str;
- true flight at ``true_rate`` Hz: ``true_off`` (n+1,), ``true_t`` (M,), ``true_pos``/``true_vel``/``true_spin``
  (M, 3);
- camera frames: ``frame_off`` (n+1,), ``frame_t`` (F,), ``frame_pos`` (F, 3) measured, ``frame_true`` (F, 3)
  the true ball centre at each frame;
- contacts: ``event_off`` (n+1,), ``event_kind`` (E,) int index into ``EVENT_KINDS``, ``event_t`` (E,),
  ``event_pos``/``event_vel_in``/``event_vel_out``/``event_spin_in``/``event_spin_out`` (E, 3);
- the paper's events (section 2.2) from the true flight, NaN where absent: ``v_t`` (n,), ``v_pos``/``v_vel``
  (n, 3) at the virtual plane; ``r_t``, ``r_pos``, ``r_vel_in``, ``r_vel_out`` at the first table bounce;
  ``h_t``, ``h_pos``, ``h_vel`` at the hit plane after the bounce;
- ``meta``: JSON (seed, preset, camera settings, planes, world dt).

:func:`load_dataset` rejects a file of another format or version, or with inconsistent shapes, with a
ValueError naming the problem.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

DATASET_FORMAT = "pingpong-trajectory-dataset"
DATASET_VERSION = 1
EVENT_KINDS = ("table", "net", "floor", "paddle")
#: the per-serve 3-vector arrays of a dataset (launch state, then the events: virtual plane, rebound, hit plane)
VEC_KEYS = (
    "serve_pos",
    "serve_vel",
    "serve_spin",
    "v_pos",
    "v_vel",
    "r_pos",
    "r_vel_in",
    "r_vel_out",
    "h_pos",
    "h_vel",
)
SCALAR_KEYS = ("v_t", "r_t", "h_t")  # the per-serve event times [s], NaN where none


@dataclass
class TrajectoryRecord:
    """One trajectory of a dataset (views into the arrays)."""

    index: int
    frame_t: np.ndarray
    frame_pos: np.ndarray
    frame_true: np.ndarray
    true_t: np.ndarray
    true_pos: np.ndarray
    true_vel: np.ndarray
    events: dict[str, float | np.ndarray]
    true_spin: np.ndarray | None = None  # (n, 3) [rad/s] where the file records it


class Dataset:
    """A loaded dataset: ``arrays`` (the file's arrays), ``meta`` (dict); ``len()``, ``[i]`` -> TrajectoryRecord."""

    def __init__(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.arrays = arrays
        self.meta = meta

    def __len__(self) -> int:
        return int(self.arrays["serve_pos"].shape[0])

    def __getitem__(self, i: int) -> TrajectoryRecord:
        a = self.arrays
        if not 0 <= i < len(self):
            raise IndexError(f"trajectory {i} out of range [0, {len(self)})")
        f0, f1 = a["frame_off"][i], a["frame_off"][i + 1]
        t0, t1 = a["true_off"][i], a["true_off"][i + 1]
        ev = {k: a[k][i] for k in VEC_KEYS + SCALAR_KEYS}
        spin = a["true_spin"][t0:t1] if "true_spin" in a else None
        return TrajectoryRecord(
            i,
            a["frame_t"][f0:f1],
            a["frame_pos"][f0:f1],
            a["frame_true"][f0:f1],
            a["true_t"][t0:t1],
            a["true_pos"][t0:t1],
            a["true_vel"][t0:t1],
            ev,
            spin,
        )

    def subset(self, idx: np.ndarray) -> Dataset:
        """A new dataset with trajectories ``idx`` (in that order)."""
        recs = [self[int(i)] for i in idx]
        a = self.arrays
        out = {k: a[k][idx] for k in VEC_KEYS + SCALAR_KEYS + ("serve_preset",)}
        for name, keys, getter in (
            ("frame", ("frame_t", "frame_pos", "frame_true"), lambda r: (r.frame_t, r.frame_pos, r.frame_true)),
            ("true", ("true_t", "true_pos", "true_vel"), lambda r: (r.true_t, r.true_pos, r.true_vel)),
        ):
            parts = [getter(r) for r in recs]
            out[f"{name}_off"] = np.concatenate([[0], np.cumsum([len(p[0]) for p in parts])]).astype(np.int64)
            for j, k in enumerate(keys):
                out[k] = np.concatenate([p[j] for p in parts]) if parts else a[k][:0]
        ts = [a["true_spin"][a["true_off"][int(i)] : a["true_off"][int(i) + 1]] for i in idx]
        out["true_spin"] = np.concatenate(ts) if ts else a["true_spin"][:0]
        eo = a["event_off"]
        sl = [np.arange(eo[int(i)], eo[int(i) + 1]) for i in idx]
        ei = np.concatenate(sl) if sl else np.zeros(0, dtype=np.int64)
        out["event_off"] = np.concatenate([[0], np.cumsum([len(s) for s in sl])]).astype(np.int64)
        for k in (
            "event_kind",
            "event_t",
            "event_pos",
            "event_vel_in",
            "event_vel_out",
            "event_spin_in",
            "event_spin_out",
        ):
            out[k] = a[k][ei]
        return Dataset(out, dict(self.meta, subset_of=len(self)))


def merge_datasets(datasets: list[Dataset]) -> Dataset:
    """One dataset holding the trajectories of ``datasets`` in order (e.g. several serve presets); ``meta`` keeps
    the common entries (virtual and hit plane, camera, world step) and lists each part's own meta under
    ``parts``. ValueError if the parts were recorded for different virtual or hit planes."""
    if not datasets:
        raise ValueError("merge_datasets needs at least one dataset")
    if len(datasets) == 1:
        return datasets[0]
    for key in ("virtual_plane_x", "hit_plane_x"):
        vals = {d.meta.get(key) for d in datasets}
        if len(vals) > 1:
            raise ValueError(f"datasets recorded for different {key} ({sorted(map(str, vals))}) cannot be merged")
    out: dict[str, np.ndarray] = {}
    first = datasets[0].arrays
    for k in first:
        if k.endswith("_off"):
            offs, base = [np.zeros(1, dtype=np.int64)], 0
            for d in datasets:
                o = d.arrays[k]
                offs.append(o[1:] + base)
                base += int(o[-1])
            out[k] = np.concatenate(offs)
        else:
            out[k] = np.concatenate([d.arrays[k] for d in datasets])
    meta = {k: v for k, v in datasets[0].meta.items() if all(d.meta.get(k) == v for d in datasets)}
    meta["parts"] = [d.meta for d in datasets]
    meta["n"] = sum(len(d) for d in datasets)
    return Dataset(out, meta)


def save_dataset(ds: Dataset, path: str | Path) -> Path:
    """Write ``ds`` as a versioned compressed npz."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        np.savez_compressed(
            fh,
            format=np.array(DATASET_FORMAT),
            version=np.array(DATASET_VERSION),
            meta=np.array(json.dumps(ds.meta)),
            **ds.arrays,
        )
    return path


_SHAPES: dict[str, tuple[str, ...]] = {
    "serve_pos": ("n", 3),
    "serve_vel": ("n", 3),
    "serve_spin": ("n", 3),
    "serve_preset": ("n",),
    "true_off": ("n1",),
    "true_t": ("M",),
    "true_pos": ("M", 3),
    "true_vel": ("M", 3),
    "true_spin": ("M", 3),
    "frame_off": ("n1",),
    "frame_t": ("F",),
    "frame_pos": ("F", 3),
    "frame_true": ("F", 3),
    "event_off": ("n1",),
    "event_kind": ("E",),
    "event_t": ("E",),
    "event_pos": ("E", 3),
    "event_vel_in": ("E", 3),
    "event_vel_out": ("E", 3),
    "event_spin_in": ("E", 3),
    "event_spin_out": ("E", 3),
    **{k: ("n", 3) for k in VEC_KEYS[3:]},
    **{k: ("n",) for k in SCALAR_KEYS},
}


def open_npz(path: Path, what: str, fmt: str):
    """Open the .npz archive at ``path`` (no pickles): FileNotFoundError if missing, ValueError naming ``what``
    and the expected format ``fmt`` if it is not a readable .npz archive."""
    if not path.exists():
        raise FileNotFoundError(2, f"{what} not found", str(path))
    if not path.is_file():
        raise ValueError(f"{path}: not a readable {what} file (expected a {fmt} .npz): not a regular file")
    try:
        with open(path, "rb") as fh:
            magic = fh.read(6)
        is_zip = zipfile.is_zipfile(path)
    except OSError as exc:
        raise ValueError(f"{path}: not a readable {what} file: {exc}") from exc
    if not is_zip and magic != b"\x93NUMPY":
        raise ValueError(f"{path}: not a readable {what} file (expected a {fmt} .npz): not a zip archive")
    try:
        z = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{path}: not a readable {what} file (expected a {fmt} .npz): {exc}") from exc
    if not hasattr(z, "files"):
        raise ValueError(f"{path}: not a {what} (.npz archive expected, got a plain array)")
    return z


def load_dataset(path: str | Path) -> Dataset:
    """Load a dataset file; ValueError (naming the problem) for another format/version or wrong shapes."""
    path = Path(path)
    z = open_npz(path, "dataset", DATASET_FORMAT)
    with z:
        for k in ("format", "version", "meta"):
            if k not in z.files:
                raise ValueError(f"{path}: not a {DATASET_FORMAT} file: missing entry {k!r}")
        if str(z["format"]) != DATASET_FORMAT:
            raise ValueError(f"{path}: format {str(z['format'])!r} is not {DATASET_FORMAT!r}")
        ver = int(z["version"])
        if ver != DATASET_VERSION:
            raise ValueError(
                f"{path}: dataset version {ver} is not supported (this code reads version {DATASET_VERSION})"
            )
        missing = [k for k in _SHAPES if k not in z.files]
        if missing:
            raise ValueError(f"{path}: dataset is missing arrays {missing}")
        arrays = {k: z[k] for k in _SHAPES}
        meta = json.loads(str(z["meta"]))
    n = arrays["serve_pos"].shape[0] if arrays["serve_pos"].ndim == 2 else -1
    dims = {
        "n": n,
        "n1": n + 1,
        "M": arrays["true_t"].shape[0],
        "F": arrays["frame_t"].shape[0],
        "E": arrays["event_t"].shape[0],
    }
    for k, spec in _SHAPES.items():
        want = tuple(dims[s] if isinstance(s, str) else s for s in spec)
        if arrays[k].shape != want:
            raise ValueError(f"{path}: array {k!r} has shape {arrays[k].shape}, expected {want}")
    for name, total in (("true", dims["M"]), ("frame", dims["F"]), ("event", dims["E"])):
        off = arrays[f"{name}_off"]
        if off[0] != 0 or off[-1] != total or np.any(np.diff(off) < 0):
            raise ValueError(f"{path}: offsets {name}_off are inconsistent with {total} rows")
    return Dataset(arrays, meta)
