import doctest
import multiprocessing as mp

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robotask.core.attributes import THREE, TWO, ObjectDesc
from robotask.profiles import model as model_module
from robotask.profiles.model import Profile
from robotask.profiles.store import ProfileError, ProfileStore, check_user


def test_doctests():
    assert doctest.testmod(model_module).failed == 0


def test_uniform_then_counts():
    p = Profile(TWO)
    assert p.probabilities("colour")["red"] == pytest.approx(1 / 6)
    p.record(ObjectDesc("ball", "red"))
    p.record(ObjectDesc("ball", "blue"))
    p.record(ObjectDesc("key", "red"))
    assert p.total("type") == 3
    assert p.probabilities("colour")["red"] == pytest.approx(2 / 3)
    assert p.probabilities("type")["ball"] == pytest.approx(2 / 3)


def test_threshold_rule_thesis_example():
    p = Profile(TWO)
    p.counts["type"].update(box=67, ball=28, key=5)
    assert p.threshold("type") == pytest.approx(0.23)
    assert p.choose("type", ["box", "ball"]) == "box"  # lead 0.39 >= 0.23
    assert p.choose("type", ["ball", "key"]) == "ball"  # lead 0.23 >= 0.23
    fresh = Profile(TWO)
    assert fresh.choose("type", ["box", "ball"]) is None  # a new user is always asked


def test_ask_when_lead_below_threshold():
    p = Profile(TWO)
    p.counts["colour"].update(red=40, blue=35, green=25)  # gaps 0.05, 0.10, 0.25, 0, 0 -> threshold 0
    assert p.threshold("colour") == 0
    assert p.choose("colour", ["red", "blue"]) == "red"
    p2 = Profile(THREE)
    p2.counts["material"].update(metal=5, plastic=5)
    assert p2.choose("material", ["metal", "plastic"]) is None


@given(st.lists(st.sampled_from(TWO.goals), max_size=30))
def test_probabilities_sum_to_one(picks):
    p = Profile(TWO)
    for g in picks:
        p.record(g)
    for cls in TWO.class_names:
        assert sum(p.probabilities(cls).values()) == pytest.approx(1.0)
        assert p.total(cls) == len(picks)


@pytest.mark.parametrize("name", ["", ".hidden", "a/b", "..", "x" * 65, "a b", "é"])
def test_bad_user_names(name):
    with pytest.raises(ProfileError):
        check_user(name)


def test_store_round_trip_and_schema(tmp_path):
    store = ProfileStore(tmp_path)
    store.update("alice", "two", lambda p: p.record(ObjectDesc("ball", "red")))
    text = (tmp_path / "alice.toml").read_text()
    assert "schema_version = 1" in text
    assert store.load("alice", "two").counts["colour"]["red"] == 1
    assert store.load("alice", "three").total("type") == 0
    assert store.users() == ["alice"]
    assert store.reset("alice") and store.users() == []


def test_corrupt_profile_is_reported_and_left_untouched(tmp_path):
    path = tmp_path / "bob.toml"
    path.write_text("this is = = not toml")
    store = ProfileStore(tmp_path)
    with pytest.raises(ProfileError, match=str(path)):
        store.load("bob", "two")
    with pytest.raises(ProfileError):
        store.update("bob", "two", lambda p: p.record(ObjectDesc("ball", "red")))
    assert path.read_text() == "this is = = not toml"
    path.write_text('schema_version = 1\n[worlds.two.colour]\nred = -3\n')
    with pytest.raises(ProfileError, match="invalid counts"):
        store.load("bob", "two")


def _hammer(directory: str, n: int) -> None:
    store = ProfileStore(directory)
    for _ in range(n):
        store.update("carol", "two", lambda p: p.record(ObjectDesc("key", "grey")))


def test_two_processes_never_lose_a_count(tmp_path):
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_hammer, args=(str(tmp_path), 200)) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    profile = ProfileStore(tmp_path).load("carol", "two")
    assert profile.total("colour") == 400 and profile.counts["type"]["key"] == 400
    assert not list(tmp_path.glob("*.tmp"))


def test_unknown_tables_are_kept_on_save(tmp_path):
    path = tmp_path / "fay.toml"
    path.write_text('schema_version = 1\n[worlds.two.flavour]\nsweet = 3\n[worlds.five.type]\nbox = 1\n')
    ProfileStore(tmp_path).update("fay", "two", lambda p: p.record(ObjectDesc("ball", "red")))
    import tomllib

    data = tomllib.loads(path.read_text())
    assert data["worlds"]["two"]["flavour"] == {"sweet": 3} and data["worlds"]["five"] == {"type": {"box": 1}}
    assert data["worlds"]["two"]["colour"]["red"] == 1


def test_stale_temp_files_are_cleaned_on_the_next_write(tmp_path):
    import os
    import time

    stale, fresh = tmp_path / ".gus.abc.tmp", tmp_path / ".gus.def.tmp"
    stale.write_text("x")
    fresh.write_text("x")
    old = time.time() - 3600
    os.utime(stale, (old, old))
    ProfileStore(tmp_path).update("gus", "two", lambda p: p.record(ObjectDesc("ball", "red")))
    assert not stale.exists() and fresh.exists()


def test_a_held_lock_times_out_naming_the_process(tmp_path):
    import fcntl
    import os

    from robotask.profiles.store import ProfileBusy

    fd = os.open(tmp_path / ".hal.lock", os.O_RDWR | os.O_CREAT)
    os.write(fd, b"777\n")
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with pytest.raises(ProfileBusy, match=r"in use by another robotask process \(pid 777\)"):
            ProfileStore(tmp_path, lock_timeout_s=0.2).update("hal", "two", lambda p: None)
    finally:
        os.close(fd)
    assert not (tmp_path / "hal.toml").exists()
