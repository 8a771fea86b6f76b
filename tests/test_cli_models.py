"""End-to-end runs of the commands against the shipped models."""

import json

import pytest
from typer.testing import CliRunner

from robotask.cli.app import app
from robotask.cli.models import translator_path, values_path

runner = CliRunner()


@pytest.fixture(autouse=True)
def profiles(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOTASK_PROFILES", str(tmp_path / "profiles"))
    return tmp_path / "profiles"


def test_models_are_shipped(world):
    assert (values_path(world) / "manifest.json").is_file()
    assert (translator_path(world) / "manifest.json").is_file()


@pytest.mark.parametrize(
    "text,expected",
    [
        ("pick up the red ball", "pickup_red AND pickup_ball"),
        ("Could you grab the blue key, please?", "pickup_blue AND pickup_key"),
        ("the red one", "pickup_red"),
        ("box", "pickup_box"),
    ],
)
def test_translate(text, expected):
    result = runner.invoke(app, ["translate", text])
    assert result.exit_code == 0 and result.output.strip() == expected


def test_translate_json_and_rejection():
    result = runner.invoke(app, ["translate", "the orange ball", "--json"])
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["expression"] is None and "orange" in data["error"] and data["text"] == "the orange ball"
    ok = json.loads(runner.invoke(app, ["translate", "pick up the ball", "--json"]).output)
    assert ok["expression"] == "pickup_ball" and ok["tokens"] == ["pickup_ball"] and 0 < ok["confidence"] <= 1


def test_translate_stdin_lines_in_order():
    result = runner.invoke(app, ["translate", "-", "--world", "three"], input="the metal key\nxyzzy\nred\n")
    assert result.exit_code == 0
    lines = result.output.strip().splitlines()
    assert lines[0] == "pickup_metal AND pickup_key" and lines[1].startswith("Error:") and lines[2] == "pickup_red"


def test_say_json_fields(profiles):
    result = runner.invoke(
        app,
        ["say", "pick up the green key", "--user", "alice", "--seed", "3", "--json", "--strategy", "q"]
        + ["--answer", "green"] * 3,
    )
    data = json.loads(result.output.strip().splitlines()[-1])
    for key in (
        "instruction",
        "expression",
        "candidates",
        "questions",
        "answers",
        "picked",
        "steps",
        "wrong_pickups",
        "profile_updated",
    ):
        assert key in data
    assert data["instruction"] == "pick up the green key"
    assert data["profile_updated"] == (data["picked"] is not None) == (profiles / "alice.toml").exists()


def test_say_needs_an_answer_and_leaves_the_profile(profiles):
    # some scene holds several balls: a new user must be asked, and without an answer nothing is saved
    for seed in range(30):
        user = f"bob{seed}"
        result = runner.invoke(app, ["say", "pick up the ball", "--user", user, "--seed", str(seed), "--json"])
        if result.exit_code == 1 and "answer" in result.output:
            assert not (profiles / f"{user}.toml").exists()
            return
    pytest.fail("no scene needed an answer")


def test_say_bad_input():
    assert runner.invoke(app, ["say", "   ", "--user", "alice"]).exit_code == 2
    result = runner.invoke(app, ["say", "the orange ball", "--user", "alice", "--seed", "1"])
    assert result.exit_code == 1 and "orange" in result.output and "Traceback" not in result.output
    assert runner.invoke(app, ["say", "the ball", "--user", "../evil"]).exit_code == 2


def test_chat_until_quit(profiles):
    result = runner.invoke(
        app,
        ["chat", "--user", "dana", "--seed", "2", "--strategy", "q"],
        input="pick up the ball\nred\nkey\nbox\nquit\n",
    )
    assert result.exit_code == 0 and "bye." in result.output


def test_profile_commands(profiles):
    from robotask.core.attributes import ObjectDesc
    from robotask.profiles.store import ProfileStore

    ProfileStore(profiles).update("erin", "two", lambda p: p.record(ObjectDesc("ball", "red")))
    assert "erin" in runner.invoke(app, ["profile", "list"]).output
    shown = runner.invoke(app, ["profile", "show", "--user", "erin"])
    assert shown.exit_code == 0 and "next time, colour: asks when the choice is red or" in " ".join(
        shown.output.split()
    )
    thesis = runner.invoke(app, ["profile", "show", "--user", "erin", "--rule", "thesis"])
    assert thesis.exit_code == 0 and "threshold" in thesis.output and "next time" not in thesis.output
    for _ in range(30):
        ProfileStore(profiles).update("erin", "two", lambda p: p.record(ObjectDesc("ball", "red")))
    shown = runner.invoke(app, ["profile", "show", "--user", "erin"])
    assert "next time, colour: picks red without asking" in " ".join(shown.output.split())
    assert (
        runner.invoke(
            app, ["profile", "set", "--user", "erin", "--risk", "0.2", "--half-life", "10", "--create"]
        ).exit_code
        == 0
    )
    shown = runner.invoke(app, ["profile", "show", "--user", "erin"])
    assert "rule: risk 0.2" in " ".join(shown.output.split()) and "half-life 10 " in " ".join(shown.output.split())
    for bad in (["--risk", "0"], ["--risk", "nan"], ["--half-life", "-1"], []):
        result = runner.invoke(app, ["profile", "set", "--user", "erin", *bad])
        assert result.exit_code == 2 and "Traceback" not in result.output, bad
    assert runner.invoke(app, ["profile", "set", "--user", "erin", "--clear"]).exit_code == 0
    assert "rule: risk 0.05" in runner.invoke(app, ["profile", "show", "--user", "erin"]).output
    assert runner.invoke(app, ["profile", "reset", "--user", "erin"], input="n\n").exit_code == 0
    assert (profiles / "erin.toml").exists()
    assert runner.invoke(app, ["profile", "reset", "--user", "erin", "--yes"]).exit_code == 0
    assert not (profiles / "erin.toml").exists()


def test_eval_is_deterministic(tmp_path):
    args = ["eval", "--strategy", "q", "--setting", "2", "--episodes", "5", "--runs", "2", "--seed", "4"]
    a = runner.invoke(app, [*args, "--json", str(tmp_path / "a.json")])
    b = runner.invoke(app, [*args, "--json", str(tmp_path / "b.json")])
    assert a.exit_code == 0 and b.exit_code == 0
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    rows = json.loads((tmp_path / "a.json").read_text())
    for key in (
        "world",
        "strategy",
        "setting",
        "ambiguity",
        "translator",
        "episodes",
        "runs",
        "accuracy",
        "accuracy_std",
        "env_steps",
        "optimal_steps",
        "questions",
        "wrong_pickups",
        "translation_errors",
    ):
        assert key in rows[0]
    assert 0 <= rows[0]["accuracy"] <= 1


def test_shipped_translator_on_a_fixed_sample_of_each_corpus_family(world):
    """Held-out templates (fixed corpus seed): every family translated right, rejections aside, almost always; right
    is the target's meaning (the reader's reading, acted on where the T5 supports it, may write it otherwise)."""
    from robotask.cli.models import load_translator
    from robotask.core.attributes import vocabulary
    from robotask.core.expr import parse
    from robotask.core.language.corpus import NO_PREFERENCE, build_corpus
    from robotask.core.language.outside import truth

    translator = load_translator(world)
    _, held = build_corpus(vocabulary(world), 11, n_train=0, n_held_out=800)
    results = translator.translate_many([e.text for e in held])
    by_family: dict[str, list[bool]] = {}
    for e, tr in zip(held, results):
        right = (
            tr.no_preference
            if e.target == NO_PREFERENCE
            else (tr.ok and tr.expression is not None and truth(world, tr.expression) == truth(world, parse(e.target)))
        )
        by_family.setdefault(e.family, []).append(right)
    assert set(by_family) == {"full", "partial", "answer", "disjunction", "negation"}
    for family, rights in by_family.items():
        assert sum(rights) / len(rights) >= 0.96, family
    assert sum(map(sum, by_family.values())) / len(held) >= 0.99


def test_eval_risk_rule_rows_and_the_beyond_suite(tmp_path):
    args = [
        "eval",
        "--strategy",
        "up+q",
        "--setting",
        "2",
        "--colour-dist",
        "skewed",
        "--type-dist",
        "skewed",
        "--episodes",
        "10",
        "--runs",
        "2",
        "--init-episodes",
        "10",
        "--seed",
        "3",
    ]
    rows = {}
    for rule in ("thesis", "risk", "oracle"):
        result = runner.invoke(app, [*args, "--rule", rule, "--json", str(tmp_path / f"{rule}.json")])
        assert result.exit_code == 0, result.output
        rows[rule] = json.loads((tmp_path / f"{rule}.json").read_text())[0]
    for rule, row in rows.items():
        assert row["rule"] == rule and 0 <= row["first_pick_accuracy"] <= 1 and row["confirmations"] >= 0
    assert rows["thesis"]["risk"] is None and rows["risk"]["risk"] == 0.05 and rows["risk"]["half_life"] == 30
    cold = runner.invoke(
        app, [*args, "--rule", "risk", "--init-episodes", "0", "--population", "5", "--json", str(tmp_path / "c.json")]
    )
    assert cold.exit_code == 0 and json.loads((tmp_path / "c.json").read_text())[0]["prior"] == "population"
    drift = runner.invoke(app, [*args, "--rule", "risk", "--switch-at", "5", "--json", str(tmp_path / "d.json")])
    assert drift.exit_code == 0 and len(json.loads((tmp_path / "d.json").read_text())[0]["wrong_curve"]) == 10
    suite = runner.invoke(
        app, ["eval", "--suite", "beyond", "--episodes", "4", "--runs", "1", "--out", str(tmp_path / "b")]
    )
    assert suite.exit_code == 0, suite.output
    report = (tmp_path / "b" / "report.md").read_text()
    assert "## calibration" in report and "## cold start" in report and "## drift" in report
    assert {p.name for p in (tmp_path / "b").glob("*.png")} == {"calibration.png", "cold_start.png", "drift.png"}


@pytest.mark.parametrize(
    "text, kind",
    [
        ("the ball on the left", "unsupported_relation"),
        ("the same as last time", "unsupported_history"),
        ("the ball and the key", "two_objects"),
        ("open the box", "unsupported_verb"),
        ("the orange ball", "unknown_word"),
        ("12345", "not_an_instruction"),
        ("?!.,", "not_an_instruction"),
    ],
)
def test_translate_json_names_the_error_kind(text, kind):
    result = runner.invoke(app, ["translate", text, "--json"])
    assert result.exit_code == 1
    assert json.loads(result.output)["error_kind"] == kind


def test_an_unsure_reading_is_confirmed_before_acting(profiles):
    # the T5 reads "any key or red ball" as a red ball or key, and gives the reader's reading no support (with a
    # determiner of its own, "any key or the red ball" is a construction the reader is known to read: acted on)
    base = ["say", "any key or red ball", "--user", "cy", "--seed", "25", "--json", "--strategy", "q"]
    yes = runner.invoke(app, [*base, "--answer", "yes", "--answer", "key", "--answer", "red"])
    data = json.loads(yes.output.strip().splitlines()[-1])
    assert data["confirmed_reading"] == "pickup_key OR pickup_red AND pickup_ball"
    assert data["confirmations"] >= 1 and data["picked"]["type"] in ("ball", "key")
    no = runner.invoke(app, [*base, "--answer", "no"])
    data = json.loads(no.output.strip().splitlines()[-1])
    assert no.exit_code == 1 and data["status"] == "not-understood" and data["picked"] is None
    assert data["confirmed_reading"] is None and not (profiles / "cz.toml").exists()
    reworded = runner.invoke(app, [*base, "--answer", "the red box"])
    data = json.loads(reworded.output.strip().splitlines()[-1])
    assert data["picked"] == {"type": "box", "colour": "red", "material": None}


def test_answers_go_through_the_same_understanding(profiles):
    base = ["say", "pick up the ball", "--user", "dee", "--seed", "25", "--json", "--strategy", "q"]
    # an answer by place picks the candidate in that place (seed 25: the red ball is the left one of the two)
    place = runner.invoke(app, [*base, "--answer", "the left one", "--answer", "blue"])
    data = json.loads(place.output.strip().splitlines()[-1])
    assert data["picked"]["colour"] == "red" and len(data["questions"]) == 1
    relation = runner.invoke(app, [*base, "--answer", "the one below the key", "--answer", "blue"])
    data = json.loads(relation.output.strip().splitlines()[-1])
    assert data["picked"]["colour"] == "blue" and len(data["questions"]) == 2
    assert "tell where things are" in data["questions"][1]
    neither = runner.invoke(app, [*base, "--answer", "neither"])
    data = json.loads(neither.output.strip().splitlines()[-1])
    assert data["status"] == "none-wanted" and data["picked"] is None
    negated = runner.invoke(app, [*base, "--answer", "not red"])
    assert json.loads(negated.output.strip().splitlines()[-1])["picked"]["colour"] == "blue"
    whichever = runner.invoke(app, [*base, "--answer", "I don't mind"])
    data = json.loads(whichever.output.strip().splitlines()[-1])
    assert data["status"] == "done" and data["shown"] == ["type"]


def test_eval_plots_answer_the_question(tmp_path):
    args = [
        "eval",
        "--strategy",
        "q",
        "--strategy",
        "up+q",
        "--setting",
        "2",
        "--colour-dist",
        "skewed",
        "--type-dist",
        "skewed",
        "--episodes",
        "5",
        "--runs",
        "2",
        "--init-episodes",
        "5",
        "--plots",
        str(tmp_path),
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    names = {p.name for p in tmp_path.glob("*.png")}
    assert {"accuracy_two.png", "env_steps_two.png", "questions_two.png", "preference_learning.png"} <= names
    assert "base_tasks_two.png" not in names  # the manifest's figures are not this run's


def test_shipped_translator_on_a_fixed_sample_of_the_grammars_held_out_templates(world):
    """The grammar's families on templates training never saw (a fixed sample): the T5 and the reader together
    get the meaning nearly always, and act at once on a wrong one almost never."""
    from robotask.cli.models import load_translator
    from robotask.core.attributes import vocabulary
    from robotask.core.expr import parse
    from robotask.core.language.grammar_corpus import grammar_examples
    from robotask.core.language.outside import truth

    translator = load_translator(world)
    held = grammar_examples(vocabulary(world), 13, 700, held_out=True)
    results = translator.translate_many([e.text for e in held])
    meaning = [
        tr.ok and tr.expression is not None and truth(world, tr.expression) == truth(world, parse(e.target))
        for e, tr in zip(held, results)
    ]
    wrong = sum(tr.ok and not tr.confirm and not right for tr, right in zip(results, meaning))
    assert sum(meaning) >= 0.93 * len(held) and wrong <= 0.01 * len(held), (sum(meaning), wrong)
    assert translator.agreement_threshold <= 1  # the shipped translators carry a calibrated threshold


# --- one loop: every verb asks, follows the profile and says what it did ------------------------------------------


def _say_json(*args: str) -> dict:
    result = runner.invoke(app, ["say", *args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "text, seed, answer, asked, fits",
    [
        # seed 25: a red and a blue ball, a green and a red box; seed 50: a yellow, a grey and a green key on the left
        ("go to the ball", 25, "red", "Which colour would you like: red or blue?", "candidates"),
        ("the key on your left", 50, "grey", "Which colour would you like: green, yellow or grey?", "candidates"),
        (
            "put the red ball next to the box",
            25,
            "green",
            "Next to which box: the red or the green one?",
            "anchor_candidates",
        ),
    ],
)
def test_every_verb_asks_one_question_and_carries_out_the_answer(text, seed, answer, asked, fits):
    record = _say_json(text, "--user", "kim", "--seed", str(seed), "--answer", answer)
    assert record["status"] == "done" and record["questions"] == [asked] and record["profile_updated"] is True
    assert len(record[fits]) >= 2
    chosen = record["anchor"] if fits == "anchor_candidates" else record["picked"]
    assert chosen["colour"] == answer


@pytest.mark.parametrize("verb", ["pick up", "go to"])
def test_the_profile_takes_over_every_verb_as_it_does_pickups(verb):
    asked = []
    for _ in range(4):
        record = _say_json(f"{verb} the ball", "--user", "lee", "--seed", "25", "--answer", "red", "--risk", "0.25")
        asked.append(len(record["questions"]))
        assert record["picked"]["colour"] == "red"
    assert asked[0] == 1 and asked[-1] == 0  # asked at first, then the profile picks red without asking


def test_the_place_of_an_anchor_is_honoured():
    # seed 15: the agent at (2, 3) facing right; a yellow key on its left at (3, 1), another on its right at (2, 5)
    from robotask.core.dynamics import Action
    from robotask.core.spec import WorldSpec
    from robotask.core.world import PickupEnv

    record = _say_json("put the ball next to the key on your left", "--user", "kim", "--seed", "15")
    assert record["status"] == "done" and record["message"] == "I put the purple ball next to the yellow key."
    env = PickupEnv(WorldSpec("two"))
    env.reset(seed=15)
    for move in record["moves"]:
        env.step(int(Action[move.upper()]))
    ball = next(o for o in env.objects() if o.desc.type == "ball")
    assert abs(ball.pos[0] - 3) + abs(ball.pos[1] - 1) == 1


def test_drop_holding_nothing_is_said_and_counts_nothing():
    result = runner.invoke(app, ["say", "drop it", "--user", "kim", "--seed", "25", "--json"])
    record = json.loads(result.stdout.strip().splitlines()[-1])
    assert result.exit_code == 1 and record["status"] == "nothing-carried" and record["profile_updated"] is False
