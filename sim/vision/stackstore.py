"""Reference stacks kept on disk, so that each machine builds a stack once: the processes
of a campaign (and the next campaign) load it instead of rendering it again.

A stack is a deterministic function of the runway, the camera, the scene seed, the stack's
configuration and the code that renders and describes it, so the file's name is a digest
of all of those (the source of the modules involved, OpenCV's and numpy's versions
included): a change to any of them makes a new file, never a stale stack.  The arrays are
stored exactly (``.npz``), so a stack loaded is the stack built, bit for bit
(tests/test_vision_references.py).  While one process builds a stack the others wait for
it (an exclusive lock on a file beside it) rather than build it too.

The directory: ``$SPECMON_CACHE_DIR``, else ``$XDG_CACHE_HOME/specmon``, else
``~/.cache/specmon``; its ``vision/`` folder.  Where it cannot be written the stack is built
in memory as before; the files can be deleted at any time.

Every change to the code or the configuration makes a new file (about 20 MB for KARB 06),
so the folder is pruned when a stack is stored (:func:`prune`): the ``KEEP`` stacks used
last are kept, and of those only the ones used within ``MAX_AGE_S``; a stack is "used" when
it is stored or loaded (its file's modification time).  A stack another process holds
(its lock taken) is never removed.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from ..camera import Camera, Pose, RunwayScene
from .align import Template
from .references import Reference, ReferenceStack, StackConfig

#: format of the files; part of the digest
FORMAT = 1
#: stacks kept in the folder, the ones used last (a campaign uses one; a few runways or
#: cameras at once, and the files of the code before an update, fit beside it)
KEEP = 8
#: a stack not used for this long is removed even when fewer are kept
MAX_AGE_S = 30 * 24 * 3600.0


def cache_dir() -> Path:
    base = os.environ.get("SPECMON_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "specmon")
    return Path(base) / "vision"


def _code_digest() -> bytes:
    import cv2

    from ..camera import geometry, markings, scene
    from . import align, features, frame, references

    h = hashlib.sha256(f"{FORMAT} {cv2.__version__} {np.__version__}".encode())
    for mod in (geometry, markings, scene, align, features, frame, references):
        h.update(Path(mod.__file__).read_bytes())
    return h.digest()


def stack_key(runway, camera: Camera, scene_seed: int, config: StackConfig) -> str:
    h = hashlib.sha256(_code_digest())
    h.update(repr((runway, camera, scene_seed, config)).encode())
    return h.hexdigest()[:24]


def stack_path(runway, camera: Camera, scene_seed: int, config: StackConfig) -> Path:
    name = "".join(ch if ch.isalnum() else "-" for ch in f"{runway.airport}-{runway.ident}")
    return cache_dir() / f"stack-{name}-{stack_key(runway, camera, scene_seed, config)}.npz"


def stored_stack(runway, camera: Camera, scene_seed: int, config: StackConfig,
                 build: Callable[[], ReferenceStack], scene: RunwayScene | None = None) -> ReferenceStack:
    """The stack from its file; built with ``build`` and stored when there is none.  With
    ``scene`` (the one the stack was rendered from), its textures are kept in the file too
    and given back to it on loading."""
    path = stack_path(runway, camera, scene_seed, config)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        return build()
    with _locked(path.with_suffix(".lock")):
        if path.exists():
            try:
                stack = load_stack(path, config, scene)
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):  # damaged: build it again
                pass
            else:
                _touch(path)
                return stack
        stack = build()
        try:
            save_stack(stack, path, scene)
        except OSError:
            return stack
    prune(path.parent)
    return stack


def _touch(path: Path) -> None:
    """Mark the file used now (its modification time): :func:`prune` keeps the stacks used last."""
    try:
        os.utime(path)
    except OSError:
        pass


def prune(directory: Path, keep: int | None = None, max_age_s: float | None = None,
          now: float | None = None) -> list[Path]:
    """Remove the stack files of ``directory`` beyond the ``keep`` (default ``KEEP``) used last
    and those not used for ``max_age_s`` (default ``MAX_AGE_S``), with their locks, and writes
    left half done (``.tmp``) older than an hour; the files removed.  A stack whose lock
    another process holds is left."""
    import time

    keep = KEEP if keep is None else keep
    max_age_s = MAX_AGE_S if max_age_s is None else max_age_s
    now = time.time() if now is None else now
    stacks = []
    for path in directory.glob("stack-*.npz"):
        try:
            stacks.append((path.stat().st_mtime, path))
        except OSError:  # removed meanwhile
            pass
    stacks.sort(key=lambda s: (-s[0], s[1].name))
    removed = []
    for rank, (used, path) in enumerate(stacks):
        if rank < keep and now - used <= max_age_s:
            continue
        if _remove_unlocked(path):
            removed.append(path)
    for tmp in directory.glob("*.tmp"):
        try:
            if now - tmp.stat().st_mtime > 3600.0:
                tmp.unlink()
                removed.append(tmp)
        except OSError:
            pass
    return removed


def _remove_unlocked(path: Path) -> bool:
    """Remove a stack file and its lock unless another process holds the lock (is loading or
    building that stack).  A process that opened the lock but has not taken it yet then locks
    a file no longer in the folder: at worst it and another build the same stack, each
    writing it whole (:func:`save_stack`)."""
    lock = path.with_suffix(".lock")
    with _locked(lock, wait=False) as held:
        if not held:
            return False
        try:
            path.unlink()
        except OSError:
            return False
        lock.unlink(missing_ok=True)
    return True


@contextmanager
def _locked(path: Path, wait: bool = True) -> Iterator[bool]:
    """An exclusive lock on ``path``, waited for; with ``wait=False`` taken only if free.
    Yields whether to go on as if held.  Not POSIX: True (no waiting; at worst two processes
    build the same stack).  The file cannot be opened: True when waiting, as no lock can be
    had; False otherwise (nobody removes what it guards unlocked)."""
    try:
        import fcntl
    except ImportError:
        yield True
        return
    try:
        fh = open(path, "a")
    except OSError:
        yield wait
        return
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except OSError:  # not waiting: held by another process
            if wait:
                raise
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def save_stack(stack: ReferenceStack, path: Path, scene: RunwayScene | None = None) -> None:
    refs = stack.refs
    arrays = {
        "pose": np.array([r.pose.as_tuple() for r in refs], float),
        "landmark_set": np.array([r.landmark_set for r in refs]),
        "landmarks_px": np.concatenate([r.landmarks_px for r in refs]),
        "n_landmarks": np.array([len(r.landmarks_px) for r in refs]),
        "ground_h": np.array([r.ground_h for r in refs]),
        "roi": np.array([r.roi for r in refs], np.int64),
        "points": np.concatenate([r.points for r in refs]),
        "descriptors": np.concatenate([r.descriptors for r in refs]),
        "n_points": np.array([len(r.points) for r in refs]),
        "region_w": np.array([r.region_w for r in refs]),
        "margin_px": np.array([r.margin_px for r in refs], float),
        "scale": np.array([r.scale for r in refs], float),
        "template": np.concatenate([r.template.image.ravel() for r in refs]),
        "template_shape": np.array([r.template.image.shape for r in refs], np.int64),
        "template_scale": np.array([r.template_scale for r in refs], float),
        "template_roi": np.array([r.template_roi for r in refs], np.int64),
        "landmark_sets": np.array(sorted(stack.landmarks_w)),
    }
    for name, pts in stack.landmarks_w.items():
        arrays["landmarks_w/" + name] = pts
    if scene is not None:
        for name, levels in scene.textures().items():
            arrays.update({f"texture/{name}/{i}": level for i, level in enumerate(levels)})
    # written beside the file and renamed: a reader never sees half a stack
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would keep it from the other users of a shared cache
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_stack(path: Path, config: StackConfig, scene: RunwayScene | None = None) -> ReferenceStack:
    with np.load(path, allow_pickle=False) as f:
        a = {k: f[k] for k in f.files}
    if scene is not None:
        levels = {}
        for key in sorted((k for k in a if k.startswith("texture/")), key=lambda k: int(k.rsplit("/", 1)[1])):
            levels.setdefault(key.split("/")[1], []).append(a[key])
        if set(levels) == {"runway", "terrain"}:
            scene.adopt_textures(levels)
    n_lm, n_pts = np.cumsum(a["n_landmarks"])[:-1], np.cumsum(a["n_points"])[:-1]
    t_sizes = np.prod(a["template_shape"], axis=1)
    landmarks = np.split(a["landmarks_px"], n_lm)
    points, descriptors = np.split(a["points"], n_pts), np.split(a["descriptors"], n_pts)
    templates = np.split(a["template"], np.cumsum(t_sizes)[:-1])
    refs = []
    for i in range(len(a["pose"])):
        image = templates[i].reshape(a["template_shape"][i])
        refs.append(Reference(i, Pose(*(float(v) for v in a["pose"][i])), str(a["landmark_set"][i]), landmarks[i],
                              a["ground_h"][i], tuple(int(v) for v in a["roi"][i]), points[i], descriptors[i],
                              a["region_w"][i], float(a["margin_px"][i]), float(a["scale"][i]), Template.of(image),
                              float(a["template_scale"][i]), tuple(int(v) for v in a["template_roi"][i])))
    lms = {str(name): a["landmarks_w/" + str(name)] for name in a["landmark_sets"]}
    return ReferenceStack(tuple(refs), lms, config)
