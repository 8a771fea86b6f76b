"""Artifacts on disk: atomic writes, SHA-256 checksums, and manifest validation, for every model and profile.

An artifact is a folder of weight files and ``manifest.json``. The manifest records, under ``checksums``, the
SHA-256 of each weight file and of the manifest itself (its canonical JSON without ``checksums``), so that a
damaged file or an edited manifest is refused at load with one message naming the file. A deliberate change goes
through ``robotask train ...``, which writes a new, sealed artifact.
"""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import importlib
import json
import math
import os
import platform
import shutil
import signal
import stat
import tempfile
import time
import typing
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from robotask.core.attributes import WORLDS
from robotask.core.errors import ArtifactError
from robotask.core.version import VERSION

MANIFEST = "manifest.json"
SHIPPED = Path(__file__).resolve().parent.parent / "models"
"""The artifacts shipped with robotask (the installed ``robotask.models`` package)."""


def shipped_artifact(kind: str, world: str, models: Path | None = None) -> Path:
    """The folder ``<kind>-<world>`` of the shipped artifacts (or of ``models``), e.g. ``models/values-two``."""
    return (models or SHIPPED) / f"{kind}-{world}"


MANIFEST_DIGEST = "manifest"  # the checksums entry of the manifest's own content


# --- atomic writes --------------------------------------------------------------------------------------------


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_target(path: str | Path) -> Path:
    """Where a write to ``path`` lands: ``path`` itself, or the file a symbolic link there points to (so the link
    stays a link). Refuses, with the OS error a write would meet, a target that exists and is not a regular file
    (a FIFO would block, a device would be replaced)."""
    target = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return target
    if not stat.S_ISREG(st.st_mode):
        raise OSError(errno.EINVAL, "not a regular file", str(path))
    return target


def atomic_write_bytes(path: str | Path, data: bytes, new_mode: int | None = None) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync'd, then renamed over it: a
    reader sees the old file or the new one, never a part.

    A symbolic link is written through (its target is replaced, the link kept); an existing file keeps its mode;
    a new one gets ``new_mode``, or by default what the umask gives any new file (0644 under the usual 022). A
    target that is not a regular file is refused (:func:`write_target`). A failed write (a full disk, a read-only
    file system) raises its ``OSError`` and leaves the old file as it was."""
    target = write_target(path)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = new_mode if new_mode is not None else 0o666 & ~_umask()
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), mode)
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def clean_stale_temps(folder: Path, prefix: str, older_than_s: float = 60.0) -> int:
    """Remove ``<prefix>*.tmp`` files in ``folder`` older than ``older_than_s`` (left by a write that was killed);
    returns how many went."""
    removed = 0
    now = time.time()
    try:
        entries = list(folder.glob(f"{prefix}*.tmp"))
    except OSError:
        return 0
    for p in entries:
        try:
            if p.is_file() and not p.is_symlink() and now - p.stat().st_mtime > older_than_s:
                p.unlink()
                removed += 1
        except OSError:
            pass
    return removed


def replace_folder(dest: Path, write: Callable[[Path], None]) -> None:
    """Build a folder with ``write(tmp)`` beside ``dest``, then put it in place of ``dest`` by renames: an
    interrupted build leaves ``dest`` as it was."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.new-"))
    try:
        write(tmp)
        # Ctrl-C waits until both renames are done, so that dest is never missing
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            if dest.exists():
                old = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.old-"))
                os.replace(dest, old / dest.name)
                os.replace(tmp, dest)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, dest)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def is_occupied(path: str | Path) -> bool:
    """Whether ``path`` is a file, or a folder with anything in it (an artifact that writing there would replace)."""
    path = Path(path)
    return any(path.iterdir()) if path.is_dir() else path.exists()


def recorded_metric(folder: str | Path, key: str) -> float | None:
    """The number ``metrics[key]`` that the manifest in ``folder`` records (None when there is no readable one)."""
    try:
        value = json.loads((Path(folder) / MANIFEST).read_bytes().decode("utf-8"))["metrics"][key]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return None
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def may_replace(folder: str | Path, key: str, new: float | None) -> tuple[bool, float | None]:
    """Keep-if-better, for every training: whether an artifact whose ``metrics[key]`` is ``new`` may take the
    place of what ``folder`` holds (nothing, or an artifact recording no better), and the value recorded there
    (None: no artifact, or none readable)."""
    old = recorded_metric(folder, key) if is_occupied(folder) else None
    return old is None or (new is not None and new >= old), old


# --- manifests -----------------------------------------------------------------------------------------------


def manifest_header(kind: str, schema_version: int, world: str, config: Any) -> dict:
    """The fields every artifact's manifest opens with: its kind and schema, its world and the whole config (a
    dataclass) it was trained with."""
    return {"kind": kind, "schema_version": schema_version, "world": world, "config": dataclasses.asdict(config)}


def versions(*packages: str) -> dict[str, str]:
    """The versions a trained artifact records: robotask, torch, Python and ``packages`` (by name; every caller is
    a training, which has imported them already)."""
    found = {"robotask": VERSION} | {name: importlib.import_module(name).__version__ for name in ("torch", *packages)}
    return {**found, "python": platform.python_version()}


# --- checksums ------------------------------------------------------------------------------------------------


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def manifest_digest(manifest: dict) -> str:
    """SHA-256 of the manifest's canonical JSON, without its ``checksums``."""
    body = {k: v for k, v in manifest.items() if k != "checksums"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def seal(manifest: dict, folder: Path, weight_files: Iterable[str]) -> dict:
    """The manifest with ``checksums`` of the weight files in ``folder`` and of itself."""
    sealed = {k: v for k, v in manifest.items() if k != "checksums"}
    checksums = {name: sha256_file(folder / name) for name in weight_files}
    checksums[MANIFEST_DIGEST] = manifest_digest(sealed)
    sealed["checksums"] = checksums
    return sealed


def write_artifact(dest: Path, manifest: dict, weights: dict[str, Callable[[Path], None]]) -> dict:
    """Write an artifact folder atomically: each ``weights[name](path)`` writes one weight file, then the sealed
    manifest; the whole folder replaces ``dest`` at once. Returns the sealed manifest."""
    sealed: dict = {}

    def build(tmp: Path) -> None:
        for name, writer in weights.items():
            writer(tmp / name)
        sealed.update(seal(manifest, tmp, weights))
        atomic_write_text(tmp / MANIFEST, json.dumps(sealed, indent=2, sort_keys=True) + "\n")

    replace_folder(dest, build)
    return sealed


def read_manifest(folder: Path, weight_files: Iterable[str], kind: str) -> dict:
    """The manifest of an artifact folder, after checking that it is a JSON object, that the weight files exist
    and that every checksum matches (:class:`ArtifactError` naming the file otherwise)."""
    path = folder / MANIFEST
    names = list(weight_files)
    if not path.is_file() or any(not (folder / n).is_file() for n in names):
        raise ArtifactError(f"no {kind} artifact at {folder} (expected {MANIFEST} and {', '.join(names)})")
    try:
        manifest = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArtifactError(f"corrupt manifest {path}: {exc}") from None
    if not isinstance(manifest, dict):
        raise ArtifactError(f"corrupt manifest {path}: not a JSON object")
    checksums = manifest.get("checksums")
    if not isinstance(checksums, dict) or any(not isinstance(checksums.get(n), str) for n in [*names, MANIFEST_DIGEST]):
        raise ArtifactError(
            f"{path}: field 'checksums' is missing or incomplete (an artifact written by "
            f"`robotask train` records the SHA-256 of {', '.join(names)} and of the manifest)"
        )
    if checksums[MANIFEST_DIGEST] != manifest_digest(manifest):
        raise ArtifactError(
            f"{path} was changed after training (its checksum does not match): "
            "retrain with `robotask train ...` instead of editing a manifest"
        )
    for name in names:
        try:
            digest = sha256_file(folder / name)
        except OSError as exc:
            raise ArtifactError(f"cannot read {folder / name}: {exc}") from None
        if digest != checksums[name]:
            raise ArtifactError(f"{folder / name} is damaged: its SHA-256 does not match the manifest's")
    return manifest


def read_weights(path: Path, torch_tensors: bool = False) -> dict[str, Any]:
    """The tensors of a safetensors weight file, as numpy arrays (with ``torch_tensors``: as torch tensors, for the
    torch backend and training; only then is torch imported)."""
    # deferred: safetensors brings numpy (or torch), which the commands that only find artifacts do without
    if torch_tensors:
        from safetensors.torch import load_file as load_tensors

        return load_tensors(str(path))
    from safetensors.numpy import load_file

    return load_file(str(path))


# --- manifest schema ------------------------------------------------------------------------------------------


def _type_ok(value: Any, hint: Any) -> bool:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return any(_type_ok(value, h) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if hint is str:
        return isinstance(value, str)
    if origin in (dict,) or hint is dict:
        return isinstance(value, dict)
    if origin in (list, tuple) or hint in (list, tuple):
        return isinstance(value, (list, tuple))
    if dataclasses.is_dataclass(hint):
        return isinstance(value, dict)
    return True


def check_fields(
    data: Any,
    cls: type,
    where: str,
    ranges: dict[str, Callable[[Any], bool]] | None = None,
    allow_missing: bool = False,
) -> dict:
    """Check that ``data`` is a dict holding exactly the fields of dataclass ``cls`` with values of their types
    (and within ``ranges``); raise :class:`ArtifactError` naming ``where`` and the field otherwise."""
    if not isinstance(data, dict):
        raise ArtifactError(f"{where}: expected an object, found {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ArtifactError(f"{where}: unknown field {unknown[0]!r}")
    for f in dataclasses.fields(cls):
        if f.name not in data:
            if allow_missing:
                continue
            raise ArtifactError(f"{where}: field {f.name!r} is missing")
        value = data[f.name]
        if not _type_ok(value, hints[f.name]):
            raise ArtifactError(f"{where}: field {f.name!r} has the wrong type ({value!r})")
        if ranges and f.name in ranges and not ranges[f.name](value):
            raise ArtifactError(f"{where}: field {f.name!r} is out of range ({value!r})")
    return data


def check_header(manifest: dict, path: Path, kind: str, schema_version: int, world: str | None) -> str:
    """Check kind, schema version and world of a manifest; returns its world."""
    if manifest.get("kind") != kind:
        raise ArtifactError(f"{path}: field 'kind' is {manifest.get('kind')!r}, not {kind!r}")
    version = manifest.get("schema_version")
    if type(version) is not int or version != schema_version:
        raise ArtifactError(
            f"{path}: field 'schema_version' is {version!r}; this robotask reads schema {schema_version}"
        )
    found = manifest.get("world")
    if found not in WORLDS:
        raise ArtifactError(f"{path}: field 'world' is {found!r}, not one of {', '.join(WORLDS)}")
    if world is not None and found != world:
        raise ArtifactError(f"{path} holds a {kind} for the {found}-attribute world, not {world}")
    return found
