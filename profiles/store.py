"""One TOML file per user: schema version, counts per world and class; atomic, locked writes; safe names."""

from __future__ import annotations

import errno
import fcntl
import os
import re
import stat
import time
import tomllib
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import tomli_w
from platformdirs import user_data_dir

from robotask.core.artifacts import atomic_write_bytes, clean_stale_temps
from robotask.core.attributes import vocabulary
from robotask.core.errors import InvalidInput, ProfileBusy, ProfileError
from robotask.core.profile import Event, Profile
from robotask.core.rules import check_half_life, check_risk

SCHEMA_VERSION = 2
"""2: counts plus the events behind them (sequence numbers for forgetting) and per-user settings; a version-1 file
(counts only) is read as it is and written back as version 2 with its counts unchanged."""
READABLE_VERSIONS = (1, 2)
WORLD_KEYS = ("seq", "legacy_seq", "events")
"""Keys of a world's table that are not attribute classes."""
ENV_VAR = "ROBOTASK_PROFILES"
LOCK_TIMEOUT_S = 5.0
"""How long a command waits for another robotask process to release a profile before it gives up."""
MAX_COUNT = 2**63 - 1  # TOML's integers are 64-bit
MAX_PROFILE_BYTES = 4 * 2**20
"""A profile larger than this is not one robotask wrote (a year of daily use is a few hundred kB)."""
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}")

__all__ = ["ProfileError", "ProfileBusy", "InvalidUserName", "ProfileStore", "check_user", "default_dir"]


class InvalidUserName(ProfileError, InvalidInput):
    """A user name that could not be a safe file name."""


def check_user(name: str) -> str:
    """Refuse names that are not letters, digits, '-', '_', '.' (no leading dot), at most 64 characters."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name.startswith("."):
        raise InvalidUserName(
            f"invalid user name {name!r}: use 1-64 letters, digits, '-', '_' or '.', not starting with a dot"
        )
    return name


def default_dir() -> Path:
    """``ROBOTASK_PROFILES`` if set, else the user's data directory."""
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR])

    return Path(user_data_dir("robotask")) / "profiles"


def _is_count(v: object) -> bool:
    return type(v) is int and 0 <= v <= MAX_COUNT


class ProfileStore:
    """Profiles under one directory: ``<dir>/<user>.toml``."""

    def __init__(self, directory: str | Path | None = None, lock_timeout_s: float = LOCK_TIMEOUT_S) -> None:
        if directory is not None and str(directory).strip() == "":
            raise InvalidInput("the profiles folder is an empty path: give a folder, or leave the option out")
        self.dir = Path(directory) if directory is not None else default_dir()
        self.lock_timeout_s = lock_timeout_s
        try:
            is_file = self.dir.exists() and not self.dir.is_dir()
        except OSError as exc:  # a name too long, a loop of links, a folder that cannot be searched
            raise ProfileError(f"cannot use the profiles folder {self.dir}: {exc.strerror or exc}") from None
        if is_file:
            raise ProfileError(f"the profiles folder {self.dir} is not a folder")

    def path(self, user: str) -> Path:
        return self.dir / f"{check_user(user)}.toml"

    def users(self) -> list[str]:
        if not self.dir.is_dir():
            return []
        try:
            names = [p.stem for p in self.dir.glob("*.toml")]
        except OSError as exc:
            raise ProfileError(f"cannot list the profiles in {self.dir}: {exc.strerror or exc}") from None
        return sorted(n for n in names if _NAME.fullmatch(n) and not n.startswith("."))

    def unreadable(self, world: str, user: str) -> str | None:
        """Why the user's profile cannot be used in ``world`` (None when it can)."""
        try:
            self.load(user, world)
        except ProfileError as exc:
            return str(exc)
        return None

    def _ensure_dir(self) -> None:
        """Create the folder if needed (a clear error when that is not possible)."""
        if self.dir.exists() and not self.dir.is_dir():
            raise ProfileError(f"the profiles folder {self.dir} is not a folder")
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ProfileError(
                f"cannot write profiles in {self.dir}: {exc.strerror or exc} "
                f"(choose another folder with --profiles-dir or ${ENV_VAR})"
            ) from None

    def check_writable(self) -> None:
        """Create the folder if needed and prove that a file can be written in it, before any work is done."""
        self._ensure_dir()
        try:
            probe = self.dir / f".write-test-{os.getpid()}.tmp"
            with open(probe, "wb") as f:
                f.write(b"")
            probe.unlink()
        except OSError as exc:
            raise ProfileError(
                f"cannot write profiles in {self.dir}: {exc.strerror or exc} "
                f"(choose another folder with --profiles-dir or ${ENV_VAR})"
            ) from None

    # --- reading --------------------------------------------------------------------------------------------

    def _read_bytes(self, path: Path) -> bytes | None:
        """The file's bytes (None when there is no profile). Only a regular file is read: it is opened without
        blocking, so a FIFO or a device at the profile's name is reported instead of hanging or reading forever."""
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
        except FileNotFoundError:
            return None
        except OSError as exc:
            if exc.errno == errno.EISDIR:
                raise ProfileError(f"the profile {path} is a folder, not a file (left untouched)") from None
            raise ProfileError(f"cannot read the profile {path}: {exc.strerror or exc} (left untouched)") from None
        try:
            st = os.fstat(fd)
            if stat.S_ISDIR(st.st_mode):
                raise ProfileError(f"the profile {path} is a folder, not a file (left untouched)")
            if not stat.S_ISREG(st.st_mode):
                raise ProfileError(f"the profile {path} is not a regular file (left untouched)")
            if st.st_size > MAX_PROFILE_BYTES:
                raise ProfileError(
                    f"the profile {path} is {st.st_size:,} bytes, more than any profile robotask "
                    f"writes ({MAX_PROFILE_BYTES:,}; left untouched)"
                )
            chunks, size = [], 0
            while size <= MAX_PROFILE_BYTES and (chunk := os.read(fd, 1 << 16)):
                chunks.append(chunk)
                size += len(chunk)
            return b"".join(chunks)
        except OSError as exc:
            raise ProfileError(f"cannot read the profile {path}: {exc.strerror or exc} (left untouched)") from None
        finally:
            os.close(fd)

    def _read(self, path: Path) -> dict:
        raw = self._read_bytes(path)
        if raw is None:
            return {"schema_version": SCHEMA_VERSION, "worlds": {}}
        try:
            data = tomllib.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError) as exc:
            why = "its tables are nested too deeply" if isinstance(exc, RecursionError) else str(exc).splitlines()[0]
            raise ProfileError(
                f"cannot read the profile {path}: {why} (left untouched; "
                f"`robotask profile reset --user {path.stem}` deletes it)"
            ) from None
        version = data.get("schema_version")
        if type(version) is not int or version not in READABLE_VERSIONS:
            raise ProfileError(
                f"the profile {path} has schema_version {version!r}; this robotask reads "
                f"{', '.join(map(str, READABLE_VERSIONS))} (left untouched)"
            )
        worlds = data.get("worlds", {})
        if not isinstance(worlds, dict) or any(not isinstance(t, dict) for t in worlds.values()):
            raise ProfileError(f"the profile {path} has a malformed [worlds] table (left untouched)")
        for world, classes in worlds.items():
            for cls, table in classes.items():
                if cls == "events" and version >= 2 and not isinstance(table, list):
                    raise ProfileError(f"the profile {path} has a malformed event list in {world} (left untouched)")
                if cls in WORLD_KEYS and version >= 2:
                    continue
                if not isinstance(table, dict) or not all(_is_count(v) for v in table.values()):
                    raise ProfileError(f"the profile {path} has invalid counts for {world}/{cls} (left untouched)")
        settings = data.get("settings", {})
        if not isinstance(settings, dict):
            raise ProfileError(f"the profile {path} has a malformed [settings] table (left untouched)")
        try:
            if "risk" in settings:
                check_risk(settings["risk"])
            if "half_life" in settings:
                check_half_life(settings["half_life"])
        except InvalidInput as exc:
            raise ProfileError(f"the profile {path}: [settings] {exc} (left untouched)") from None
        return data

    def _profile(self, data: dict, world: str, path: Path) -> Profile:
        voc = vocabulary(world)
        raw = data.get("worlds", {}).get(world, {})
        counts: dict[str, dict[str, int]] = {}
        for cls in voc.classes:
            table = raw.get(cls.name, {})
            if any(k not in cls.values for k in table):
                raise ProfileError(f"the profile {path} has invalid counts for {world}/{cls.name} (left untouched)")
            counts[cls.name] = dict(table)
        seq, legacy_seq = raw.get("seq", 0), raw.get("legacy_seq", 0)
        if not (_is_count(seq) and _is_count(legacy_seq) and legacy_seq <= seq):
            raise ProfileError(f"the profile {path} has an invalid sequence number in {world} (left untouched)")
        events = []
        last = legacy_seq
        for e in raw.get("events", []):
            if (
                not isinstance(e, dict)
                or not _is_count(e.get("seq"))
                or not last < e["seq"] <= seq
                or any(
                    k != "seq" and (k not in voc.class_names or e[k] not in voc.attribute_class(k).values) for k in e
                )
            ):
                raise ProfileError(f"the profile {path} has an invalid event in {world}: {e!r} (left untouched)")
            last = e["seq"]
            events.append(Event(e["seq"], {k: v for k, v in e.items() if k != "seq"}))
        profile = Profile(voc, counts, events, seq, legacy_seq)
        for cls in voc.class_names:
            if any(n < 0 for n in profile.legacy(cls).values()):
                raise ProfileError(
                    f"the profile {path} lists more {world}/{cls} events than it counts: its counts "
                    "would decay below zero (left untouched)"
                )
        return profile

    def settings(self, user: str) -> dict:
        """The user's own settings (``risk``, ``half_life``), as far as the profile sets them."""
        return dict(self._read(self.path(user)).get("settings", {}))

    def population(
        self, world: str, exclude: str, on_skip: Callable[[str], None] | None = None
    ) -> dict[str, list[dict[str, int]]]:
        """Per class, the count tables of every other readable profile in the store (for a pooled prior; no
        counts leave this method by name). An unreadable profile is skipped, and ``on_skip`` gets the reason: one
        user's broken file never breaks another user's command."""
        out: dict[str, list[dict[str, int]]] = {c: [] for c in vocabulary(world).class_names}
        for name in self.users():
            if name == exclude:
                continue
            try:
                profile = self.load(name, world)
            except ProfileError as exc:
                if on_skip is not None:
                    on_skip(str(exc))
                continue
            for cls in out:
                out[cls].append(dict(profile.counts[cls]))
        return out

    def set_settings(self, user: str, **values: float | None) -> dict:
        """Set (a value) or clear (None) the user's settings, under the lock; returns them."""
        for key, value in values.items():
            if key == "risk" and value is not None:
                check_risk(value)
            if key == "half_life" and value is not None:
                check_half_life(value)
        path = self.path(user)
        with self._locked(user):
            data = self._read(path)
            settings = data.setdefault("settings", {})
            for key, value in values.items():
                if value is None:
                    settings.pop(key, None)
                else:
                    settings[key] = float(value)
            data["schema_version"] = SCHEMA_VERSION
            data["user"] = user
            self._write(path, data)
        return dict(settings)

    def load(self, user: str, world: str) -> Profile:
        """The user's profile in ``world`` (uniform when the user is new)."""
        path = self.path(user)
        return self._profile(self._read(path), world, path)

    # --- writing --------------------------------------------------------------------------------------------

    @contextmanager
    def _locked(self, user: str):
        self._ensure_dir()  # opening the lock and the atomic write report an unwritable folder themselves
        lock_path = self.dir / f".{check_user(user)}.lock"
        try:  # never follow a symlink planted at the lock's name
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise ProfileError(f"the lock file {lock_path} is a symbolic link: remove it") from None
            raise ProfileError(f"cannot open the lock file {lock_path}: {exc.strerror or exc}") from None
        try:
            deadline = time.monotonic() + self.lock_timeout_s
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() >= deadline:
                        holder = _read_pid(fd)
                        raise ProfileBusy(
                            f"the profile of {user} is in use by another robotask process"
                            + (f" (pid {holder})" if holder else "")
                            + f"; waited {self.lock_timeout_s:g} s. "
                            "Finish or stop that process, then try again"
                        ) from None
                    time.sleep(0.05)
            # who holds the lock, for the message of a process that gives up waiting; a full disk is no reason to fail
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            except OSError:
                pass
            try:
                yield
            finally:
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def update(self, user: str, world: str, change: Callable[[Profile], None]) -> Profile:
        """Read, change and write the user's profile under an exclusive lock, atomically. Tables this version
        does not know (another world's, another class's) are kept as they were."""
        path = self.path(user)
        with self._locked(user):
            data = self._read(path)
            profile = self._profile(data, world, path)
            change(profile)
            table = data.setdefault("worlds", {}).setdefault(world, {})
            for cls, values in profile.counts.items():
                if any(v > MAX_COUNT for v in values.values()):
                    raise ProfileError(
                        f"the profile {path}: a count of {world}/{cls} would exceed TOML's integer range"
                    )
                table[cls] = dict(values)
            if profile.seq > MAX_COUNT:
                raise ProfileError(
                    f"the profile {path}: its sequence number in {world} would exceed TOML's integer "
                    "range (left as it was; `robotask profile reset` starts it again)"
                )
            table["seq"], table["legacy_seq"] = profile.seq, profile.legacy_seq
            table["events"] = [{"seq": e.seq, **e.values} for e in profile.events]
            data["schema_version"] = SCHEMA_VERSION
            data["user"] = user
            self._write(path, data)
        return profile

    def reset(self, user: str) -> bool:
        """Delete the user's profile; returns whether there was one."""
        path = self.path(user)
        if path.is_dir():
            raise ProfileError(f"the profile {path} is a folder, not a file (left untouched)")
        if path.exists() and not path.is_file():
            raise ProfileError(f"the profile {path} is not a regular file (left untouched)")
        with self._locked(user):
            try:
                if path.exists():
                    path.unlink()
                    return True
            except OSError as exc:
                raise ProfileError(f"cannot delete the profile {path}: {exc.strerror or exc}") from None
        return False

    def _write(self, path: Path, data: dict) -> None:
        clean_stale_temps(self.dir, f".{path.stem}.")
        try:
            atomic_write_bytes(path, tomli_w.dumps(data).encode("utf-8"), new_mode=0o600)
        except OSError as exc:
            raise ProfileError(f"cannot write the profile {path}: {exc.strerror or exc} (left as it was)") from None


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text.isdigit() else None
    except (OSError, ValueError):
        return None
