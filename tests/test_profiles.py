import doctest
import multiprocessing as mp

import pytest
from hypothesis import given
from hypothesis import settings as hyp_settings
from hypothesis import strategies as st

from robotask.core import profile as model_module
from robotask.core.attributes import THREE, TWO, ObjectDesc
from robotask.core.profile import Profile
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
    assert "schema_version = 2" in text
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
    path.write_text("schema_version = 1\n[worlds.two.colour]\nred = -3\n")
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
    path.write_text("schema_version = 1\n[worlds.two.flavour]\nsweet = 3\n[worlds.five.type]\nbox = 1\n")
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


# --- the posterior, forgetting and the risk rule --------------------------------------------------------------


def test_posterior_by_hand():
    p = Profile(TWO)
    for colour in ("red", "red", "blue"):
        p.record(ObjectDesc("ball", colour))
    post = p.posterior("colour")  # Jeffreys: (f + 0.5) / (3 + 6 * 0.5)
    assert post["red"] == pytest.approx(2.5 / 6) and post["blue"] == pytest.approx(1.5 / 6)
    assert post["green"] == pytest.approx(0.5 / 6)
    prior = {v: 0.0 for v in TWO.attribute_class("colour").values} | {"blue": 4.0, "red": 1.0}
    assert p.posterior("colour", prior)["blue"] == pytest.approx(5 / 8)


def test_decay_by_hand():
    p = Profile(TWO)
    for colour in ("red", "blue", "blue"):  # sequence numbers 1, 2, 3
        p.record(ObjectDesc("ball", colour))
    f = p.effective_counts("colour", half_life=2.0)
    assert f["red"] == pytest.approx(0.5 ** (2 / 2)) and f["blue"] == pytest.approx(0.5**0.5 + 1.0)
    assert p.effective_counts("colour", half_life=0) == {v: float(n) for v, n in p.counts["colour"].items()}
    assert p.counts["colour"]["blue"] == 2  # the stored counts never decay


def test_decay_depends_on_sequence_numbers_only(tmp_path):
    store = ProfileStore(tmp_path)
    for colour in ("red", "blue"):
        store.update("ida", "two", lambda p, c=colour: p.record(ObjectDesc("ball", c)))
    first = store.load("ida", "two").effective_counts("colour", 5.0)
    import time

    time.sleep(0.05)
    assert store.load("ida", "two").effective_counts("colour", 5.0) == first


def test_version_1_profile_is_migrated_with_its_counts_exact(tmp_path):
    path = tmp_path / "jo.toml"
    v1 = (
        'schema_version = 1\nuser = "jo"\n\n[worlds.two.type]\nbox = 67\nball = 28\nkey = 5\n\n'
        "[worlds.two.colour]\nred = 3\n\n[worlds.three.material]\nmetal = 9\nplastic = 1\n"
    )
    path.write_text(v1)
    store = ProfileStore(tmp_path)
    before = store.load("jo", "two")
    assert before.counts["type"] == {"box": 67, "ball": 28, "key": 5} and before.seq == 0
    store.update("jo", "two", lambda p: p.record(ObjectDesc("key", "red")))
    import tomllib

    data = tomllib.loads(path.read_text())
    assert data["schema_version"] == 2
    assert data["worlds"]["two"]["type"] == {"box": 67, "ball": 28, "key": 6}
    assert data["worlds"]["two"]["colour"]["red"] == 4
    assert data["worlds"]["three"]["material"] == {"metal": 9, "plastic": 1}  # another world: untouched
    after = store.load("jo", "two")
    assert after.legacy("type") == {"box": 67, "ball": 28, "key": 5} and after.seq == 1
    # the migrated counts decay from the migration on, as of sequence number 0
    assert after.effective_counts("type", 1.0)["box"] == pytest.approx(67 * 0.5)


def test_events_that_outnumber_the_counts_are_refused(tmp_path):
    path = tmp_path / "kim.toml"
    path.write_text(
        "schema_version = 2\n[worlds.two]\nseq = 2\nlegacy_seq = 0\n"
        'events = [{seq = 1, colour = "red"}, {seq = 2, colour = "red"}]\n[worlds.two.colour]\nred = 1\n'
    )
    with pytest.raises(ProfileError, match="decay below zero"):
        ProfileStore(tmp_path).load("kim", "two")


@pytest.mark.parametrize("settings", ["risk = 1.5", "risk = nan", "half_life = -3", "risk = true"])
def test_bad_settings_are_refused(tmp_path, settings):
    (tmp_path / "lee.toml").write_text(f"schema_version = 2\n[settings]\n{settings}\n")
    with pytest.raises(ProfileError, match="settings"):
        ProfileStore(tmp_path).settings("lee")


def test_population_prior_favours_what_the_household_chooses():
    from robotask.core.population import fit_prior

    prior = fit_prior(
        [{"box": 1, "ball": 9, "key": 0}, {"box": 0, "ball": 8, "key": 2}, {"box": 1, "ball": 10, "key": 1}]
    )
    assert max(prior, key=prior.get) == "ball" and prior["ball"] > 3 * prior["key"]
    assert fit_prior([{"box": 3, "ball": 0, "key": 0}]) is None  # one other user: no pooled prior


from robotask.core.rules import RiskRule, object_probabilities  # noqa: E402

_colour = st.sampled_from(TWO.attribute_class("colour").values)
_type = st.sampled_from(TWO.attribute_class("type").values)
_objects = st.lists(st.builds(ObjectDesc, _type, _colour), min_size=2, max_size=5, unique=True)
_weights = st.lists(st.floats(0.01, 1.0), min_size=9, max_size=9)


def _probs(w: list[float]) -> dict[str, dict[str, float]]:
    t, c = TWO.attribute_class("type").values, TWO.attribute_class("colour").values
    return {"type": dict(zip(t, w[:3])), "colour": dict(zip(c, w[3:]))}


@hyp_settings(max_examples=200, deadline=None)
@given(_objects, _weights, st.sampled_from([0.01, 0.05, 0.1, 0.3]))
def test_risk_rule_never_picks_below_one_minus_risk(cands, w, risk):
    probs = _probs(w)
    rule = RiskRule(risk)
    best, p = rule.pick(cands, probs)
    assert p == pytest.approx(max(object_probabilities(cands, probs).values()))
    if rule.confident(cands, probs):
        assert p >= 1 - risk - 1e-9
    else:
        assert rule.question(cands, probs, TWO) in ("type", "colour")
        assert rule.expected_questions(cands, probs, TWO) >= 1


def _question_rate(n: int, risk: float) -> float:
    """Share of fixed candidate pairs the rule asks about, after ``n`` choices drawn in the true proportions."""
    true = {"red": 0.8, "blue": 0.15, "green": 0.05}
    p = Profile(TWO)
    for value, share in true.items():
        for _ in range(round(share * n)):
            p.record(ObjectDesc("ball", value), ["colour"])
    probs = {"colour": p.posterior("colour"), "type": p.posterior("type")}
    pairs = [(ObjectDesc("ball", a), ObjectDesc("ball", b)) for a in true for b in true if a < b]
    return sum(not RiskRule(risk).confident(list(pair), probs) for pair in pairs) / len(pairs)


@pytest.mark.parametrize("risk", [0.05, 0.1, 0.2])
def test_more_evidence_never_raises_the_question_rate(risk):
    rates = [_question_rate(n, risk) for n in (0, 20, 40, 80, 160, 320)]
    assert all(b <= a for a, b in zip(rates, rates[1:])), rates


def test_the_household_prior_yields_to_the_users_own_choices(tmp_path):
    """11 colour choices of one's own (red 3, green 3, blue 2, yellow 2, grey 1) against 6 by 4 other users who
    chose red: the user's own ranking stands, and the prior decides only where the user has no history."""
    from robotask.profiles.preferences import AskSettings, beliefs
    from robotask.profiles.store import ProfileStore

    store = ProfileStore(tmp_path)
    own = ["red", "green", "blue", "yellow", "grey", "red", "green", "blue", "yellow", "red", "green"]
    for colour in own:
        store.update("me", "two", lambda p, c=colour: p.record(ObjectDesc("ball", c), ["colour"]))
    for name, colours in (("a", ["red", "red"]), ("b", ["red", "red"]), ("c", ["red"]), ("d", ["purple"])):
        for colour in colours:
            store.update(name, "two", lambda p, c=colour: p.record(ObjectDesc("ball", c), ["colour"]))
    settings = AskSettings()
    profile = store.load("me", "two")
    alone = beliefs(profile, settings, None).probs["colour"]
    pooled = beliefs(profile, settings, store.population("two", "me")).probs["colour"]
    rank = lambda table: sorted(table, key=lambda v: -table[v])  # noqa: E731
    assert rank(pooled)[:5] == rank(alone)[:5]
    assert abs(pooled["green"] - alone["green"]) < 0.05 and pooled["red"] < 0.35
    newcomer = beliefs(store.load("new", "two"), settings, store.population("two", "new")).probs["colour"]
    assert rank(newcomer)[0] == "red"  # a first interaction still knows what the household chooses
