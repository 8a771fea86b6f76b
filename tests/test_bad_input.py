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
        result = _check([*SAY, "--strategy", "q", "--answer", "red", "--answer", "red"], 1,
                        "in use by another robotask process (pid 4242)", [profiles / "alice.toml"])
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
        input=b"pick up the red ball\n\xff ball\n12345\n", capture_output=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in proc.stdout.decode().splitlines()]
    assert rows[0]["expression"] == "pickup_red AND pickup_ball"
    assert rows[1]["error_kind"] == "invalid_text" and rows[2]["error_kind"] == "not_an_instruction"
    assert b"Traceback" not in proc.stderr


def test_translate_closed_stdin():
    proc = subprocess.run(
        [sys.executable, "-m", "robotask.cli", "translate", "-"], capture_output=False, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, timeout=120, preexec_fn=lambda: os.close(0),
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
@pytest.mark.parametrize("artifact, weights", [("values-two", "values.safetensors"), ("translator-two", "model.safetensors")])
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
    result = _check(["translate", "pick up the ball", "--models", str(models)] if artifact.startswith("translator")
                    else ["say", "pick up the ball", "--user", "zed", "--seed", "1", "--models", str(models),
                          "--profiles-dir", str(tmp_path / "p")], 1, needle, [models])
    assert str(path) in "".join(result.stderr.split()).replace("\n", "") or str(path.parent) in "".join(result.stderr.split())


def test_manifest_invalid_utf8(tmp_path):
    models = _models_copy(tmp_path)
    (models / "values-two" / "manifest.json").write_bytes(b'{"kind": "\xff"}')
    _check(["say", "pick up the ball", "--user", "zed", "--models", str(models), "--profiles-dir", str(tmp_path / "p")],
           1, "corrupt manifest", [models])


# --- scene / say / eval / train: options ---------------------------------------------------------------------


@pytest.mark.parametrize("args", [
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
])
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


@pytest.mark.parametrize("args, needle", [
    (["--json", "/etc/passwd/x.json"], "not a folder"),
    (["--json", str(Path(__file__).parent)], "is a folder"),
    (["--plots", "/etc/passwd"], "is a file"),
    (["--suite", "thesis", "--out", "/etc/passwd"], "is a file"),
])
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
            [sys.executable, "-m", "robotask.cli", "train", "values", "--world", "two", "--out", str(models / "values-two"),
             "--overwrite", "--steps", "3000", "--warmup", "500", "--eval-every", "40", "--eval-episodes", "3",
             "--final-episodes", "3", "--threads", "1"],
            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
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


@pytest.mark.parametrize("args", [["--risk", "0"], ["--risk", "1"], ["--risk", "nan"], ["--risk", "-0.1"],
                                  ["--half-life", "-1"], ["--half-life", "nan"], ["--rule", "bayes"]])
def test_bad_preference_options(profiles, args):
    (profiles / "alice.toml").write_text("schema_version = 2\n")
    _check([*SAY, *args], 2, "", [profiles])
    _check(["eval", "--strategy", "up+q", "--episodes", "1", "--runs", "1", *args], 2, "", [profiles])
