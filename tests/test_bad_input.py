"""Bad input, corrupt files and held locks, grouped by command: every case ends with a message on stderr, a
non-zero exit code, no traceback, and every file it touched unchanged."""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robotask.cli.app import app
from robotask.core.artifacts import seal

MODELS = Path(__file__).resolve().parent.parent / "models"
runner = CliRunner()


def _snapshot(*roots: Path) -> dict[str, str]:
    out = {}
    for root in roots:
        if root.is_file():
            out[str(root)] = hashlib.sha256(root.read_bytes()).hexdigest()
        elif root.is_dir():
            for p in sorted(root.rglob("*")):
                if p.is_file() and not p.is_symlink():
                    out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _check(args: list[str], code: int | None, needle: str, touched: list[Path], env: dict | None = None, input=None):
    before = _snapshot(*touched, MODELS)
    result = runner.invoke(app, args, env=env, input=input)
    assert result.exit_code != 0 and (code is None or result.exit_code == code), (result.exit_code, result.output)
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.stderr.strip(), "the message goes to stderr"
    assert needle.lower() in " ".join(result.stderr.split()).lower(), result.stderr
    assert _snapshot(*touched, MODELS) == before, "a file it touched changed"
    return result


@pytest.fixture
def profiles(tmp_path, monkeypatch) -> Path:
    d = tmp_path / "profiles"
    d.mkdir()
    monkeypatch.setenv("ROBOTASK_PROFILES", str(d))
    return d


SAY = ["say", "pick up the ball", "--user", "alice", "--seed", "1", "--answer", "red"]


# --- say / chat / profile: the profile store ---------------------------------------------------------------


def test_profiles_dir_that_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    _check([*SAY, "--profiles-dir", str(f)], 2, "not a folder", [f])


def test_profiles_dir_empty_path(tmp_path):
    _check([*SAY, "--profiles-dir", ""], 2, "empty path", [tmp_path])


def test_profiles_dir_that_cannot_be_created(tmp_path):
    _check([*SAY, "--profiles-dir", "/proc/robotask-no-such-folder"], 2, "cannot write profiles", [])


def test_unwritable_home_without_profiles_dir(tmp_path, monkeypatch):
    monkeypatch.delenv("ROBOTASK_PROFILES", raising=False)
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    _check(SAY, 2, "cannot write profiles", [], env={"HOME": "/proc/robotask-home", "ROBOTASK_PROFILES": ""})


CORRUPT_PROFILES = {
    "not toml": "this is = = not toml",
    "invalid utf-8": b"schema_version = 1\n# \xff\xfe\n",
    "worlds is a number": "schema_version = 1\nworlds = 5\n",
    "a world is a number": "schema_version = 1\n[worlds]\ntwo = 5\n",
    "schema_version true": "schema_version = true\n",
    "schema_version 1.0": "schema_version = 1.0\n",
    "future schema": "schema_version = 99\n",
    "settings risk 2": "schema_version = 2\n[settings]\nrisk = 2.0\n",
    "events beyond counts": 'schema_version = 2\n[worlds.two]\nseq = 1\nevents = [{seq = 1, colour = "red"}]\n',
    "negative count": "schema_version = 1\n[worlds.two.colour]\nred = -3\n",
    "count beyond 64 bits": f"schema_version = 1\n[worlds.two.colour]\nred = {2**70}\n",
    "boolean count": "schema_version = 1\n[worlds.two.colour]\nred = true\n",
    "float count": "schema_version = 1\n[worlds.two.colour]\nred = 1.5\n",
    "unknown value": "schema_version = 1\n[worlds.two.colour]\norange = 2\n",
}


@pytest.mark.parametrize("case", sorted(CORRUPT_PROFILES))
@pytest.mark.parametrize("command", ["say", "show"])
def test_corrupt_profile_same_message_and_code_everywhere(profiles, case, command):
    path = profiles / "alice.toml"
    content = CORRUPT_PROFILES[case]
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    args = SAY if command == "say" else ["profile", "show", "--user", "alice"]
    _check(args, 2, str(path), [profiles])


def test_profile_that_is_a_folder(profiles):
    (profiles / "alice.toml").mkdir()
    _check(["profile", "reset", "--user", "alice", "--yes"], 2, "is a folder", [profiles])
    _check(SAY, 2, "is a folder", [profiles])


def test_profile_show_unknown_user_names_the_known_ones(profiles):
    (profiles / "alice.toml").write_text("schema_version = 1\n")
    _check(["profile", "show", "--user", "alcie"], 1, "known users: alice", [profiles])


@pytest.mark.parametrize("name", ["../evil", ".hidden", "a b", ""])
def test_bad_user_names(profiles, name):
    _check(["say", "pick up the ball", "--user", name], 2, "invalid user name", [profiles])
    _check(["profile", "reset", "--user", name, "--yes"], 2, "invalid user name", [profiles])


def test_held_lock_gives_up_with_a_message(profiles):
    (profiles / "alice.toml").write_text("schema_version = 1\n")
    lock = profiles / ".alice.lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT)
    os.write(fd, b"4242\n")
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        start = time.monotonic()
        result = _check(
            [*SAY, "--strategy", "q", "--answer", "red", "--answer", "red"],
            1,
            "in use by another robotask process (pid 4242)",
            [profiles / "alice.toml"],
        )
        assert time.monotonic() - start < 10 + 5  # the 5 s lock timeout plus loading the models
        start = time.monotonic()
        _check(["profile", "reset", "--user", "alice", "--yes"], 1, "in use by another robotask process", [])
        assert time.monotonic() - start < 10
        assert "Traceback" not in result.output
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def test_lock_file_symlink_is_not_followed(profiles, tmp_path):
    target = tmp_path / "elsewhere"
    (profiles / "alice.toml").write_text("schema_version = 1\n")
    (profiles / ".alice.lock").symlink_to(target)
    _check(["profile", "reset", "--user", "alice", "--yes"], 2, "symbolic link", [profiles])
    assert not target.exists()


# --- text that is not text ---------------------------------------------------------------------------------


def test_invalid_utf8_instruction_and_answer(profiles):
    _check(["say", "pick up the \udcff ball", "--user", "alice"], 2, "not valid UTF-8", [profiles])
    _check([*SAY, "--answer", "r\udcffed"], 2, "not valid UTF-8", [profiles])
    _check(["translate", "\udcff ball"], 1, "not valid UTF-8", [])


def test_translate_stdin_reports_a_bad_line_and_translates_the_others():
    proc = subprocess.run(
        [sys.executable, "-m", "robotask.cli", "translate", "-", "--json"],
        input=b"pick up the red ball\n\xff ball\n12345\n",
        capture_output=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in proc.stdout.decode().splitlines()]
    assert rows[0]["expression"] == "pickup_red AND pickup_ball"
    assert rows[1]["error_kind"] == "invalid_text" and rows[2]["error_kind"] == "not_an_instruction"
    assert b"Traceback" not in proc.stderr


def test_translate_closed_stdin():
    proc = subprocess.run(
        [sys.executable, "-m", "robotask.cli", "translate", "-"],
        capture_output=True,
        timeout=120,
        preexec_fn=lambda: os.close(0),
    )
    assert proc.returncode == 1 and b"stdin is closed" in proc.stderr and b"Traceback" not in proc.stderr


@pytest.mark.parametrize("text", ["12345", "?!.,", "   "])
def test_not_an_instruction_everywhere(profiles, text):
    assert runner.invoke(app, ["translate", text]).exit_code == 1
    result = runner.invoke(app, ["say", text, "--user", "alice", "--seed", "1"])
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert not (profiles / "alice.toml").exists()


# --- model files ---------------------------------------------------------------------------------------------


def _models_copy(tmp_path: Path) -> Path:
    dest = tmp_path / "models"
    shutil.copytree(MODELS, dest, ignore=shutil.ignore_patterns("__init__.py", "__pycache__"))
    return dest


@pytest.mark.parametrize("fraction", [0.0, 0.003, 0.31, 0.5, 0.77, 0.999])
@pytest.mark.parametrize(
    "artifact, weights", [("values-two", "values.safetensors"), ("translator-two", "model.safetensors")]
)
def test_one_flipped_byte_anywhere_is_detected_at_load(tmp_path, artifact, weights, fraction):
    models = _models_copy(tmp_path)
    path = models / artifact / weights
    data = bytearray(path.read_bytes())
    offset = min(len(data) - 1, int(fraction * len(data)))
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))
    if artifact.startswith("values"):
        from robotask.core.errors import ArtifactError
        from robotask.core.values import ValueFunctions

        with pytest.raises(ArtifactError, match="damaged"):
            ValueFunctions.load(models / artifact, "two")
    else:
        _check(["translate", "the green box or the red ball", "--models", str(models)], 1, "damaged", [models])


def test_flipped_weights_stop_say_before_it_acts(tmp_path, profiles):
    models = _models_copy(tmp_path)
    path = models / "values-two" / "values.safetensors"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))
    _check([*SAY, "--models", str(models)], 1, "damaged", [models, profiles])


def _edit_manifest(models: Path, artifact: str, edit, reseal: bool) -> Path:
    path = models / artifact / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest = edit(manifest)
    if reseal and isinstance(manifest, dict):  # a manifest whose checksums agree: the schema itself must refuse it
        weights = "values.safetensors" if artifact.startswith("values") else "model.safetensors"
        manifest = seal(manifest, models / artifact, [weights])
    path.write_text(json.dumps(manifest))
    return path


def _set(path: str, value):
    def edit(m):
        node = m
        keys = path.split(".")
        for k in keys[:-1]:
            node = node[k]
        if value is KeyError:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
        return m

    return edit


MANIFEST_CASES = {
    "a list": ("values-two", lambda m: [], "not a JSON object"),
    "no network": ("values-two", _set("network", KeyError), "'network'"),
    "network null": ("values-two", _set("network", None), "'network'"),
    "extra network field": ("values-two", _set("network.depth", 3), "unknown field 'depth'"),
    "iterations 2": ("values-two", _set("network.iterations", "2"), "'iterations'"),
    "tile size 0": ("values-two", _set("network.tile_size", 0), "'tile_size'"),
    "unknown arch": ("values-two", _set("network.arch", "resnet"), "'arch'"),
    "schema true": ("values-two", _set("schema_version", True), "'schema_version'"),
    "another world": ("values-two", _set("world", "four"), "'world'"),
    "no checksums": ("values-two", _set("checksums", KeyError), "'checksums'"),
    "threshold high": ("translator-two", _set("metrics.confidence_threshold", "high"), "confidence_threshold"),
    "threshold 7": ("translator-two", _set("metrics.confidence_threshold", 7), "confidence_threshold"),
    "translator config extra": ("translator-two", _set("config.layers", 9), "unknown field 'layers'"),
}


@pytest.mark.parametrize("case", sorted(MANIFEST_CASES))
@pytest.mark.parametrize("reseal", [False, True])
def test_malformed_manifests_are_refused_naming_the_file(tmp_path, case, reseal):
    artifact, edit, needle = MANIFEST_CASES[case]
    models = _models_copy(tmp_path)
    path = _edit_manifest(models, artifact, edit, reseal and case != "no checksums")
    if not reseal and case not in ("a list", "no checksums"):
        needle = "changed after training"
    result = _check(
        ["translate", "pick up the ball", "--models", str(models)]
        if artifact.startswith("translator")
        else [
            "say",
            "pick up the ball",
            "--user",
            "zed",
            "--seed",
            "1",
            "--models",
            str(models),
            "--profiles-dir",
            str(tmp_path / "p"),
        ],
        1,
        needle,
        [models],
    )
    # the file or its folder is named (a long path is shortened in the middle, its end kept)
    assert path.parent.name in "".join(result.stderr.split())


def test_manifest_invalid_utf8(tmp_path):
    models = _models_copy(tmp_path)
    (models / "values-two" / "manifest.json").write_bytes(b'{"kind": "\xff"}')
    _check(
        ["say", "pick up the ball", "--user", "zed", "--models", str(models), "--profiles-dir", str(tmp_path / "p")],
        1,
        "corrupt manifest",
        [models],
    )


# --- scene / say / eval / train: options ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "args",
    [
        ["scene", "--seed", "-5"],
        ["say", "pick up the ball", "--user", "alice", "--seed", "-5"],
        ["chat", "--user", "alice", "--seed", "-5"],
        ["eval", "--seed", "-5", "--episodes", "1", "--runs", "1"],
        ["train", "values", "--tile-size", "0"],
        ["train", "values", "--tile-size", "-3"],
        ["train", "values", "--lr", "-1"],
        ["train", "values", "--lr", "nan"],
        ["train", "values", "--eps-start", "2"],
        ["train", "values", "--steps", "0"],
        ["train", "translator", "--seed", "-1"],
    ],
)
def test_out_of_range_options(args, profiles):
    _check(args, 2, "invalid value", [profiles])


PREFERENCES = {
    "type is a number": "type = 5\n",
    "nan": "[type]\nbox = nan\n",
    "inf": "[type]\nbox = inf\n",
    "huge": "[type]\nbox = 1e308\nball = 1e308\n",
    "boolean": "[type]\nbox = true\n",
    "unknown value": "[type]\ncar = 1\n",
    "unknown class": "[flavour]\nsweet = 1\n",
    "not toml": "[type\n",
    "all zero": "[type]\nbox = 0\n",
}


@pytest.mark.parametrize("case", sorted(PREFERENCES))
def test_bad_preferences_file(tmp_path, case):
    f = tmp_path / "prefs.toml"
    f.write_text(PREFERENCES[case])
    _check(["eval", "--preferences", str(f), "--episodes", "1", "--runs", "1"], 2, str(f), [f])


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--json", "/etc/passwd/x.json"], "not a folder"),
        (["--json", str(Path(__file__).parent)], "is a folder"),
        (["--plots", "/etc/passwd"], "is a file"),
        (["--suite", "thesis", "--out", "/etc/passwd"], "is a file"),
    ],
)
def test_eval_output_paths_checked_before_the_work(args, needle):
    start = time.monotonic()
    _check(["eval", "--episodes", "50", "--runs", "10", *args], 2, needle, [])
    assert time.monotonic() - start < 20  # refused up front, not after the evaluation


def test_train_into_an_existing_artifact_needs_overwrite(tmp_path):
    models = _models_copy(tmp_path)
    _check(["train", "values", "--out", str(models / "values-two"), "--steps", "10"], 2, "--overwrite", [models])
    _check(["train", "translator", "--out", str(models / "translator-two"), "--steps", "1"], 2, "--overwrite", [models])


# --- interrupted training ------------------------------------------------------------------------------------


def test_sigint_at_a_random_moment_of_training_never_changes_a_model(tmp_path):
    import random
    import signal

    models = _models_copy(tmp_path)
    before = _snapshot(models, MODELS)
    rng = random.Random(20261215)
    codes = []
    for trial in range(5):
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "robotask.cli",
                "train",
                "values",
                "--world",
                "two",
                "--out",
                str(models / "values-two"),
                "--overwrite",
                "--steps",
                "3000",
                "--warmup",
                "500",
                "--eval-every",
                "40",
                "--eval-episodes",
                "3",
                "--final-episodes",
                "3",
                "--threads",
                "1",
            ],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(rng.uniform(0.5, 9.0))
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=300)
        codes.append(proc.returncode)
        assert proc.returncode in (0, 130), err
        assert "Traceback" not in err
        assert proc.returncode == 0 or "interrupted" in err.lower()
        assert _snapshot(models, MODELS) == before, f"trial {trial} changed a model"
    assert 130 in codes
    # what the interrupted runs kept went to runs/, never over the good artifact
    for run in (tmp_path / "runs").glob("values-two-*"):
        assert (run / "manifest.json").is_file() and (run / "values.safetensors").is_file()


@pytest.mark.parametrize(
    "args",
    [
        ["--risk", "0"],
        ["--risk", "1"],
        ["--risk", "nan"],
        ["--risk", "-0.1"],
        ["--half-life", "-1"],
        ["--half-life", "nan"],
        ["--rule", "bayes"],
    ],
)
def test_bad_preference_options(profiles, args):
    (profiles / "alice.toml").write_text("schema_version = 2\n")
    _check([*SAY, *args], 2, "", [profiles])
    _check(["eval", "--strategy", "up+q", "--episodes", "1", "--runs", "1", *args], 2, "", [profiles])


# === hardening 2: new classes of hostile input =================================================================
# Each case: the exit code, one line on stderr, no traceback, no hang (a timeout), every touched file unchanged.


def _one_line_error(stderr: str) -> None:
    lines = [line for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("Error:")]
    assert len(errors) == 1, stderr
    assert "Traceback" not in stderr


def _cli(
    args: list[str], input: bytes | None = None, timeout: float = 60, env: dict | None = None, stdin=None
) -> subprocess.CompletedProcess:
    """The real command in a child process (for what CliRunner cannot show: a hang, a signal, stdin)."""
    return subprocess.run(
        [sys.executable, "-m", "robotask.cli", *args],
        input=input,
        capture_output=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
        stdin=stdin,
    )


# --- terminal injection and rich markup in what people type ---


@pytest.mark.parametrize(
    "args",
    [
        ["say", "pick up the \x1b[31mred ball", "--user", "alice", "--seed", "25", "--answer", "red"],
        [*SAY[:-1], "re\x1b[2Jd"],
        [*SAY[:-1], "re\x07d"],
        ["say", "pick up the [/] ball", "--user", "alice", "--seed", "25", "--answer", "red"],
        [*SAY[:-1], "[/red]"],
        [*SAY[:-1], "[bold]red"],
    ],
)
def test_typed_escapes_and_markup_are_shown_as_text(profiles, args):
    result = runner.invoke(app, args)
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert "\x1b" not in result.output and "\x07" not in result.output, result.output
    assert "MarkupError" not in result.output


def test_chat_lines_with_markup_and_escapes(profiles):
    result = runner.invoke(
        app,
        ["chat", "--user", "alice", "--seed", "3"],
        input="pick up the [/] ball\n\x1b[2Jpick up the \x1b]0;x\x07key\n[/red]\nquit\n",
    )
    assert result.exit_code == 0, result.output
    assert "\x1b" not in result.output and "\x07" not in result.output
    assert "[/]" in result.output  # the person's text is shown as typed, not swallowed as markup


def test_translate_echoes_no_control_bytes():
    for text in ("pick up the \x1b[31mred ball", "pick up the \x1b[31mxyzzy\x07 ball"):
        result = runner.invoke(app, ["translate", text])
        assert result.exit_code in (0, 1) and "\x1b" not in result.output and "\x07" not in result.output


def test_error_messages_are_one_line_with_control_bytes_escaped(profiles):
    result = runner.invoke(app, ["say", "pick up the ball", "--user", "bad\nname\x1b"])
    assert result.exit_code == 2
    _one_line_error(result.stderr)
    assert "\x1b" not in result.stderr


# --- size ---


def test_a_megabyte_line_to_chat_is_refused_at_once(profiles):
    start = time.monotonic()
    result = runner.invoke(app, ["chat", "--user", "alice", "--seed", "3"], input="x" * 1_000_000 + "\nquit\n")
    assert time.monotonic() - start < 30
    assert result.exit_code == 0 and "limit is 1,000" in result.output
    assert len(result.output) < 20_000  # the line is not echoed back whole


def test_a_megabyte_answer_is_refused_at_once(profiles):
    start = time.monotonic()
    _check([*SAY[:-1], "r" * 1_000_000], 2, "limit is 1,000", [profiles])
    assert time.monotonic() - start < 30


@pytest.mark.parametrize(
    "args, needle",
    [
        (["eval", "--episodes", str(2**63)], "--episodes"),
        (["eval", "--runs", str(2**70)], "--runs"),
        (["eval", "--episodes", "1000000", "--runs", "10000"], "the limit is"),
        (["eval", "--init-episodes", str(2**40)], "--init-episodes"),
        (["eval", "--seed", str(2**64)], "--seed"),
        (["say", "the ball", "--user", "alice", "--seed", str(2**64)], "--seed"),
        (["scene", "--seed", str(2**80)], "--seed"),
        (["train", "translator", "--steps", str(2**63)], "--steps"),
        (["train", "values", "--steps", str(2**63)], "--steps"),
    ],
)
def test_counts_and_seeds_have_upper_bounds(profiles, args, needle):
    _check(args, 2, needle, [profiles])


# --- the file system ---


def test_a_profile_that_is_a_fifo_is_refused_without_blocking(profiles):
    os.mkfifo(profiles / "alice.toml")
    for args in (SAY, ["profile", "show", "--user", "alice"], ["profile", "set", "--user", "alice", "--risk", "0.1"]):
        proc = _cli(args, timeout=60, env={"ROBOTASK_PROFILES": str(profiles)}, stdin=subprocess.DEVNULL)
        assert proc.returncode == 2, proc.stderr
        _one_line_error(proc.stderr.decode())
        assert b"not a regular file" in proc.stderr


def test_another_users_fifo_does_not_block_alice(profiles):
    os.mkfifo(profiles / "bob.toml")
    (profiles / "carol.toml").write_text('schema_version = 2\nuser = "carol"\n')
    proc = _cli(SAY, timeout=120, env={"ROBOTASK_PROFILES": str(profiles)}, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr
    assert b"bob.toml" in proc.stderr and b"Traceback" not in proc.stderr
    assert (profiles / "alice.toml").is_file()


def test_a_profile_linked_to_a_device_is_refused(profiles):
    (profiles / "alice.toml").symlink_to("/dev/zero")
    _check(["profile", "show", "--user", "alice"], 2, "not a regular file", [profiles])
    _check(SAY, 2, "not a regular file", [profiles])


@pytest.mark.parametrize(
    "make",
    [
        lambda tmp: tmp / ("x" * 300) / "profiles",  # one component longer than NAME_MAX
        lambda tmp: tmp.joinpath(*(["y" * 200] * 30)),  # a path longer than PATH_MAX
    ],
)
def test_profiles_paths_too_long(tmp_path, make):
    folder = make(tmp_path)
    for args in (
        SAY,
        ["profile", "list"],
        ["profile", "show", "--user", "alice"],
        ["profile", "reset", "--user", "alice", "--yes"],
    ):
        result = _check([*args, "--profiles-dir", str(folder)], 2, "profiles folder", [tmp_path])
        _one_line_error(result.stderr)


@pytest.mark.parametrize(
    "command",
    [
        ["profile", "show", "--user", "alice"],
        ["profile", "list"],
        ["profile", "reset", "--user", "alice", "--yes"],
        ["profile", "set", "--user", "alice", "--risk", "0.1"],
    ],
)
def test_profiles_dir_that_is_a_file_is_bad_input_everywhere(tmp_path, command):
    f = tmp_path / "file"
    f.write_text("x")
    _check([*command, "--profiles-dir", str(f)], 2, "not a folder", [f])


@pytest.mark.parametrize("command", [SAY, ["profile", "set", "--user", "alice", "--risk", "0.1"]])
def test_a_full_disk_while_writing_the_profile(profiles, monkeypatch, command):
    runner.invoke(app, ["profile", "set", "--user", "alice", "--half-life", "20", "--create"])
    before = (profiles / "alice.toml").read_bytes()

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    result = _check(command, None, "No space left on device", [profiles])
    _one_line_error(result.stderr)
    assert (profiles / "alice.toml").read_bytes() == before
    assert not [p for p in profiles.iterdir() if p.name.endswith(".tmp")]


# --- outputs ---


EVAL_SMALL = ["eval", "--strategy", "baseline", "--episodes", "2", "--runs", "1"]


def test_json_through_a_symlink_keeps_the_link_and_updates_its_target(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    result = runner.invoke(app, [*EVAL_SMALL, "--json", str(link)])
    assert result.exit_code == 0, result.output
    assert link.is_symlink() and json.loads(target.read_text())


def test_json_over_a_file_keeps_its_mode_and_a_new_file_follows_the_umask(tmp_path):
    old = tmp_path / "old.json"
    old.write_text("old")
    old.chmod(0o644)
    assert runner.invoke(app, [*EVAL_SMALL, "--json", str(old)]).exit_code == 0
    assert old.stat().st_mode & 0o777 == 0o644
    mask = os.umask(0o022)
    try:
        new = tmp_path / "new.json"
        assert runner.invoke(app, [*EVAL_SMALL, "--json", str(new)]).exit_code == 0
        assert new.stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(mask)


def test_a_json_output_that_is_a_fifo_is_refused(tmp_path):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    proc = _cli([*EVAL_SMALL, "--json", str(fifo)], timeout=120)
    assert proc.returncode != 0 and b"Traceback" not in proc.stderr
    _one_line_error(proc.stderr.decode())


def test_a_symlinked_profile_stays_a_link(profiles, tmp_path):
    real = tmp_path / "elsewhere.toml"
    real.write_text('schema_version = 2\nuser = "alice"\n')
    (profiles / "alice.toml").symlink_to(real)
    assert runner.invoke(app, SAY).exit_code == 0
    assert (profiles / "alice.toml").is_symlink() and "[worlds" in real.read_text()


# --- corrupt profiles ---


@pytest.mark.parametrize(
    "text",
    [
        "schema_version = 2\n[worlds.two]\nseq = 1\nevents = 3\n",
        'schema_version = 2\n[worlds.two]\nseq = 1\nevents = "x"\n',
        "schema_version = 2\n[worlds.two]\nseq = 1\nevents = [3]\n",
        "schema_version = 2\n[worlds.two]\nseq = 1\nevents = [{seq = 1, colour = [1]}]\n",
        "schema_version = 2\nworlds = 3\n",
        "schema_version = 2\n" + "x = " + "[" * 3000 + "]" * 3000 + "\n",
        "schema_version = 2\n" + "".join(f"[{'a.' * i}a]\n" for i in range(1, 40)) + "\n",
        "schema_version = 2\nx = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n",
    ],
)
def test_malformed_profiles_are_reported_not_crashed_on(profiles, text):
    (profiles / "alice.toml").write_text(text)
    for command in (SAY, ["profile", "show", "--user", "alice"]):
        result = runner.invoke(app, command)
        assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
        assert "Traceback" not in result.output and "RecursionError" not in result.output


def test_sequence_at_the_end_of_tomls_range_is_refused_not_written(profiles):
    top = 2**63 - 1
    (profiles / "alice.toml").write_text(
        f'schema_version = 2\nuser = "alice"\n[worlds.two]\nseq = {top}\nlegacy_seq = {top}\nevents = []\n'
        "[worlds.two.colour]\nred = 3\n[worlds.two.type]\nball = 3\n"
    )
    result = _check(SAY, 2, "TOML's integer range", [profiles / "alice.toml"])
    _one_line_error(result.stderr)
    assert runner.invoke(app, ["profile", "show", "--user", "alice"]).exit_code == 0


# --- another user's profile ---


@pytest.mark.parametrize(
    "bad",
    [
        "schema_version = 2\n[worlds.two]\nseq = 1\nevents = 3\n",
        "not toml [",
        "schema_version = 2\nx = " + "[" * 3000 + "]" * 3000 + "\n",
    ],
)
def test_bobs_corrupt_profile_never_breaks_alices(profiles, bad):
    (profiles / "bob.toml").write_text(bad)
    (profiles / "carol.toml").write_text('schema_version = 2\nuser = "carol"\n')
    bob = (profiles / "bob.toml").read_bytes()
    result = runner.invoke(app, SAY)
    assert result.exit_code == 0, result.output
    assert "bob.toml" in result.stderr and "household prior" in result.stderr
    assert "[worlds.two" in (profiles / "alice.toml").read_text()  # alice's update is kept
    assert (profiles / "bob.toml").read_bytes() == bob
    listed = runner.invoke(app, ["profile", "list"])
    assert listed.exit_code == 0 and "bob  (unreadable" in listed.output and "alice\n" in listed.output
    assert runner.invoke(app, ["profile", "show", "--user", "alice"]).exit_code == 0


# --- models checked against what they are ---


def test_a_translator_folder_with_the_other_worlds_weights(tmp_path):
    models = _models_copy(tmp_path)
    shutil.copy(models / "translator-three" / "model.safetensors", models / "translator-two" / "model.safetensors")
    _edit_manifest(models, "translator-two", lambda m: m, reseal=True)
    result = _check(["translate", "the red ball", "--models", str(models)], 1, "do not match its manifest", [models])
    _one_line_error(result.stderr)
    assert str(models / "translator-two") in result.stderr


@pytest.mark.parametrize(
    "field, value", [("t5.d_model", 999), ("t5.num_heads", 8), ("t5.num_layers", 3), ("config.d_ff", 256)]
)
def test_a_translator_manifest_edited_and_resealed(tmp_path, field, value):
    models = _models_copy(tmp_path)
    _edit_manifest(models, "translator-two", _set(field, value), reseal=True)
    result = _check(["translate", "the red ball", "--models", str(models)], 1, "translator", [models])
    _one_line_error(result.stderr)


# --- signals ---


# from 0.3 s on: an interrupt during the interpreter's own start-up (site, runpy) lands before any robotask code
@pytest.mark.parametrize("delay", [0.3, 0.5, 0.8, 1.2])
@pytest.mark.parametrize("command", ["say", "reset", "eval"])
def test_ctrl_c_early_is_one_line_and_exit_130(tmp_path, delay, command):
    import signal

    profiles = tmp_path / "profiles"
    profiles.mkdir()
    (profiles / "alice.toml").write_text('schema_version = 2\nuser = "alice"\n')
    before = _snapshot(profiles)
    args = {
        "say": SAY,
        "reset": ["profile", "reset", "--user", "alice", "--yes"],
        "eval": [*EVAL_SMALL, "--json", str(tmp_path / "out.json")],
    }[command]
    script = Path(sys.executable).parent / "robotask"  # the console script people run
    proc = subprocess.Popen(
        [str(script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "ROBOTASK_PROFILES": str(profiles)},
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # it finished before the signal
        return
    assert b"Traceback" not in err, err
    if not err.strip():
        # on a loaded machine the interrupt may still land in the interpreter's own start-up, before robotask's
        # first line: Python ends silently, by the signal or with 130
        assert proc.returncode in (130, -2), proc.returncode
    else:
        assert proc.returncode == 130 and err.decode().strip().splitlines()[-1] == "Interrupted.", (
            proc.returncode,
            err,
        )
    after = {k: v for k, v in _snapshot(profiles).items() if not k.endswith(".lock")}  # the lock is robotask's own
    assert after == before or command == "reset" and after == {}  # a profile is deleted whole, or not at all
    assert not (tmp_path / "out.json").exists() or json.loads((tmp_path / "out.json").read_text())


# --- translate -: one output line per input line ---


@pytest.mark.parametrize("separator", ["\u2028", "\u2029", "\x85", "\x0c", "\x0b", "\x1c", "\x1e", "\r"])
def test_translate_stdin_splits_on_newlines_only(separator):
    lines = [f"the red{separator}ball", "the blue key", f"a box{separator}"]
    proc = _cli(["translate", "-", "--json"], input=("\n".join(lines) + "\r\n").encode())
    assert proc.returncode == 0, proc.stderr
    rows = proc.stdout.decode().split("\n")
    assert rows[-1] == "" and len(rows) - 1 == len(lines)
    assert json.loads(rows[1])["expression"] == "pickup_blue AND pickup_key"


# --- options that contradict each other or cannot be met ---


def test_clear_with_a_setting_is_refused(profiles):
    runner.invoke(app, ["profile", "set", "--user", "alice", "--risk", "0.2", "--create"])
    _check(["profile", "set", "--user", "alice", "--clear", "--risk", "0.1"], 2, "--clear", [profiles])
    _check(["profile", "set", "--user", "alice", "--clear", "--half-life", "3"], 2, "--clear", [profiles])


def test_replay_fractions_past_one_are_refused(tmp_path):
    _check(
        ["train", "values", "--pickup-fraction", "0.7", "--noop-fraction", "0.4", "--out", str(tmp_path / "v")],
        2,
        "at most 1",
        [tmp_path],
    )
    assert not (tmp_path / "v").exists()


def test_reset_with_stdin_closed_asks_for_yes(profiles):
    runner.invoke(app, ["profile", "set", "--user", "alice", "--risk", "0.2", "--create"])
    before = _snapshot(profiles)
    proc = _cli(
        ["profile", "reset", "--user", "alice"], env={"ROBOTASK_PROFILES": str(profiles)}, stdin=subprocess.DEVNULL
    )
    assert proc.returncode == 0 and b"kept" in proc.stdout  # stdin at its end: not confirmed
    proc = subprocess.run(
        f"{sys.executable} -m robotask.cli profile reset --user alice <&-",
        shell=True,
        capture_output=True,
        env={**os.environ, "ROBOTASK_PROFILES": str(profiles)},
        timeout=60,
    )
    assert proc.returncode == 2 and b"--yes" in proc.stderr
    _one_line_error(proc.stderr.decode())
    assert _snapshot(profiles) == before


def test_paths_with_markup_are_echoed_as_typed(tmp_path):
    out = tmp_path / "[bold]x[/].json"
    result = runner.invoke(app, [*EVAL_SMALL, "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "[bold]x[/].json" in result.output and out.exists()


HELD_WITH_A_THREAD = """
import os, signal, threading, time
from robotask.cli import entry
threading.Thread(target=time.sleep, args=(30,), daemon=True).start()  # a library's thread: SIGINT not blocked there
try:
    with entry._sigint_held():
        os.kill(os.getpid(), signal.SIGINT)
        t = time.time()
        # the other thread takes the signal when the scheduler lets it (late on a busy machine): wait until it has
        # been recorded, so that it is known to have arrived inside the block
        while not entry._pending and time.time() - t < 20:
            pass
        print("inside done", flush=True)
except KeyboardInterrupt:
    print("interrupted after the block", flush=True)
"""


def test_ctrl_c_held_back_even_when_another_thread_takes_the_signal():
    """Blocking SIGINT in the main thread alone lets another thread take it, and Python then raises
    KeyboardInterrupt in the main thread all the same, inside the held block (inside torch's C++ start-up that
    aborts the process): the interrupt must wait for the block's end."""
    out = subprocess.run([sys.executable, "-c", HELD_WITH_A_THREAD], capture_output=True, text=True, timeout=30)
    assert out.stdout.split("\n")[:2] == ["inside done", "interrupted after the block"], (out.stdout, out.stderr)
