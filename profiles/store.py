"""One TOML file per user: schema version, counts per world and class; atomic, locked writes; safe names."""

from __future__ import annotations

import fcntl
import os
import re
import tempfile
import tomllib
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import tomli_w

from robotask.core.attributes import vocabulary
from robotask.profiles.model import Profile

SCHEMA_VERSION = 1
ENV_VAR = "ROBOTASK_PROFILES"
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}")


class ProfileError(ValueError):
    """A bad user name or an unreadable, corrupt profile (reported with its path, left untouched)."""


def check_user(name: str) -> str:
    """Refuse names that are not letters, digits, '-', '_', '.' (no leading dot), at most 64 characters."""
    if not _NAME.fullmatch(name or "") or name.startswith("."):
        raise ProfileError(
            f"invalid user name {name!r}: use 1-64 letters, digits, '-', '_' or '.', not starting with a dot"
        )
    return name


def default_dir() -> Path:
    """``ROBOTASK_PROFILES`` if set, else the user's data directory."""
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR])
    from platformdirs import user_data_dir

    return Path(user_data_dir("robotask")) / "profiles"


class ProfileStore:
    """Profiles under one directory: ``<dir>/<user>.toml``."""

    def __init__(self, directory: str | Path | None = None) -> None:
        self.dir = Path(directory) if directory else default_dir()

    def path(self, user: str) -> Path:
        return self.dir / f"{check_user(user)}.toml"

    def users(self) -> list[str]:
        if not self.dir.is_dir():
            return []
        return sorted(p.stem for p in self.dir.glob("*.toml") if _NAME.fullmatch(p.stem) and not p.stem.startswith("."))

    def _read(self, path: Path) -> dict:
        if not path.exists():
            return {"schema_version": SCHEMA_VERSION, "worlds": {}}
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ProfileError(f"cannot read the profile {path}: {exc} (left untouched)") from None
        if data.get("schema_version") != SCHEMA_VERSION or not isinstance(data.get("worlds", {}), dict):
            raise ProfileError(f"the profile {path} has an unknown schema (left untouched)")
        return data

    def _profile(self, data: dict, world: str, path: Path) -> Profile:
        voc = vocabulary(world)
        raw = data.get("worlds", {}).get(world, {})
        counts: dict[str, dict[str, int]] = {}
        for cls in voc.classes:
            table = raw.get(cls.name, {})
            if not isinstance(table, dict) or any(
                not isinstance(v, int) or isinstance(v, bool) or v < 0 for v in table.values()
            ) or any(k not in cls.values for k in table):
                raise ProfileError(f"the profile {path} has invalid counts for {world}/{cls.name} (left untouched)")
            counts[cls.name] = dict(table)
        return Profile(voc, counts)

    def load(self, user: str, world: str) -> Profile:
        """The user's profile in ``world`` (uniform when the user is new)."""
        path = self.path(user)
        return self._profile(self._read(path), world, path)

    @contextmanager
    def _locked(self, user: str):
        self.dir.mkdir(parents=True, exist_ok=True)
        lock_path = self.dir / f".{check_user(user)}.lock"
        with open(lock_path, "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def update(self, user: str, world: str, change: Callable[[Profile], None]) -> Profile:
        """Read, change and write the user's profile under an exclusive lock, atomically."""
        path = self.path(user)
        with self._locked(user):
            data = self._read(path)
            profile = self._profile(data, world, path)
            change(profile)
            data.setdefault("worlds", {})[world] = {c: dict(v) for c, v in profile.counts.items()}
            data["schema_version"] = SCHEMA_VERSION
            data["user"] = user
            self._write(path, data)
        return profile

    def reset(self, user: str) -> bool:
        """Delete the user's profile; returns whether there was one."""
        path = self.path(user)
        with self._locked(user):
            if path.exists():
                path.unlink()
                return True
        return False

    def _write(self, path: Path, data: dict) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=f".{path.stem}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                tomli_w.dump(data, f)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
