"""`robotask chat` in a real pseudo-terminal, as a person types: what they see, line by line."""

from __future__ import annotations

import os
import re
import sys

import pytest

pexpect = pytest.importorskip("pexpect")

ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\r")
SCENE = re.compile(r"scene \d+")
YOU = r"(?:\x1b\[[0-9;]*m)*you(?:\x1b\[[0-9;]*m)*: "
"""The prompt, with the bold that rich gives it even without colour."""


def _clean(text: str) -> str:
    return ANSI.sub("", text)


@pytest.fixture
def chat(tmp_path):
    env = {
        **os.environ,
        "NO_COLOR": "1",
        "COLUMNS": "160",
        "LINES": "50",
        "HF_HUB_OFFLINE": "1",
        "ROBOTASK_PROFILES": str(tmp_path / "profiles"),
    }
    # seed 22: the first scene holds a red, a blue and a purple ball, and no yellow one
    child = pexpect.spawn(
        sys.executable,
        ["-m", "robotask.cli", "chat", "--user", "pat", "--seed", "22", "--strategy", "r"],
        env=env,
        encoding="utf-8",
        timeout=60,
        dimensions=(50, 160),
    )
    seen: list[str] = []

    class Session:
        def expect(self, pattern: str) -> str:
            child.expect(pattern)
            text = _clean(child.before + child.after)
            seen.append(text)
            return text

        def say(self, line: str) -> None:
            child.sendline(line)

        def transcript(self) -> str:
            return "".join(seen)

    yield Session()
    child.close(force=True)


def test_a_conversation_in_a_terminal(chat):
    first = chat.expect(YOU)
    assert "Hello pat. Tell me what to fetch" in first and "help" in first
    assert len(SCENE.findall(first)) == 1

    chat.say("pick up the xyzzy")  # an unknown word: said once, same scene
    after = chat.expect(YOU)
    assert after.count("I don't know the word 'xyzzy'") == 1 and not SCENE.search(after)

    chat.say("pick up the ball")  # a random pick: said with the way to change it, no question; the scene goes on
    picked = chat.expect(r"Say \"no, the \w+ one\" to change it\.[\s\S]*?" + YOU)
    assert "candidates: red ball, blue ball, purple ball" in picked  # in the order questions list them
    assert "(chosen at random)" in picked and len(re.findall(r"scene \d+, now", picked)) == 1

    chat.say("no, the yellow one")  # a correction at the next prompt, naming an absent object: said so, then a question
    asked = chat.expect(r"Which colour would you like: \w+ or \w+\?\s*" + YOU)
    assert "let me change that" in asked and "I can't see a yellow ball here." in asked
    assert "down first" in asked and "⊖" in asked

    chat.say("")  # an empty Enter asks again without using a try
    chat.expect(r"Which colour would you like: \w+ or \w+\?\s*" + YOU)
    chat.say("green")  # an answer that fits no option: which options there are, and the way out
    again = chat.expect(r"Which colour would you like: (\w+) or (\w+)\? \(or say \"neither\"\)\s*" + YOU)
    assert "There is no green one among them." in again
    options = re.findall(r"Which colour would you like: (\w+) or (\w+)\?", again)[-1]

    chat.say(options[0])  # the right answer: picked, profile saved, the same scene drawn again
    done = chat.expect(YOU)
    assert f"I picked up the {options[0]} ball." in done and "(profile saved)" in done
    assert len(re.findall(r"scene \d+, now", done)) == 1

    chat.say("help")
    shown = chat.expect(YOU)
    assert "Commands, at any prompt" in shown and "quit" in shown and not SCENE.search(shown)

    chat.say("new")
    assert len(SCENE.findall(chat.expect(YOU))) == 1

    chat.say("quit")
    assert "bye." in chat.expect(r"bye\.")

    lines = [line.rstrip() for line in chat.transcript().splitlines() if line.strip()]
    repeats = [a for a, b in zip(lines, lines[1:]) if a == b and not set(a) <= set("█ 0123456789")]
    assert not repeats, f"printed twice in a row: {repeats}"


@pytest.mark.parametrize("columns", [80, 120, 200])
def test_eval_table_is_whole_in_a_terminal(columns):
    """At any width the eval output shows every cell whole: the table where it fits, else a block per row."""
    env = {**os.environ, "NO_COLOR": "1", "HF_HUB_OFFLINE": "1"}
    env.pop("COLUMNS", None)
    child = pexpect.spawn(
        sys.executable,
        ["-m", "robotask.cli", "eval", "--strategy", "q", "--strategy", "up+q", "--episodes", "5", "--runs", "2"],
        env=env,
        encoding="utf-8",
        timeout=120,
        dimensions=(50, columns),
    )
    child.expect(pexpect.EOF)
    text = _clean(child.before)
    tail = text[text.index("robotask eval") :]
    assert "…" not in tail and "accuracy" in tail and "100.00%" in tail
    assert all(len(line) <= columns for line in tail.splitlines())
    if columns >= 120:  # tables (split where the whole one is wider), not a block per row
        assert "┃ # ┃" in tail or "┃ world" in tail


def _spawn_chat(tmp_path, strategy: str = "q", seed: int = 22):
    env = {
        **os.environ,
        "NO_COLOR": "1",
        "COLUMNS": "160",
        "LINES": "50",
        "HF_HUB_OFFLINE": "1",
        "ROBOTASK_PROFILES": str(tmp_path / "profiles"),
    }
    return pexpect.spawn(
        sys.executable,
        ["-m", "robotask.cli", "chat", "--user", "pat", "--seed", str(seed), "--strategy", strategy],
        env=env,
        encoding="utf-8",
        timeout=60,
        dimensions=(50, 160),
    )


QUESTION = r"Which colour would you like: [\w, ]+\?\s*" + YOU


def test_chat_commands_work_during_a_question(tmp_path):
    child = _spawn_chat(tmp_path)
    child.expect(YOU)
    child.sendline("pick up the ball")
    child.expect(QUESTION)
    child.sendline("help")  # the help, then the same question again
    child.expect(QUESTION)
    assert "Commands, at any prompt" in _clean(child.before)
    child.sendline("profile")
    child.expect(QUESTION)
    assert "no choices counted yet" in _clean(child.before)
    child.sendline("?")
    child.expect(QUESTION)
    child.sendline("cancel")  # the request is dropped, the scene stays
    child.expect(YOU)
    assert "Cancelled" in _clean(child.before) and not SCENE.search(_clean(child.before))
    child.sendline("pick up the ball")
    child.expect(QUESTION)
    child.sendline("new")  # a new scene, from the question
    child.expect(YOU)
    assert len(SCENE.findall(_clean(child.before))) == 1
    child.sendline("pick up the ball")
    child.expect([QUESTION, YOU])
    child.sendline("quit")  # leaves from wherever it is asked
    child.expect(pexpect.EOF)
    assert "bye." in _clean(child.before)
    child.close()
    assert child.exitstatus == 0


@pytest.mark.parametrize("key", ["\x03", "\x04"])
@pytest.mark.parametrize("where", ["prompt", "question"])
def test_ctrl_c_and_ctrl_d_leave_cleanly_everywhere(tmp_path, key, where):
    child = _spawn_chat(tmp_path)
    child.expect(YOU)
    if where == "question":
        child.sendline("pick up the ball")
        child.expect(QUESTION)
    child.send(key)
    child.expect(pexpect.EOF)
    text = _clean(child.before)
    child.close()
    assert child.exitstatus == 0, text
    assert "Traceback" not in text
    assert any(line.strip() == "bye." for line in text.splitlines()), text  # said on a line of its own


# --- one loop: every verb in a conversation that goes on ------------------------------------------------------------


def _chat(tmp_path, seed: int, strategy: str = "q"):
    child = _spawn_chat(tmp_path, strategy, seed)
    child.expect(YOU)

    def say(line: str, until: str = YOU) -> str:
        child.sendline(line)
        child.expect(until)
        return _clean(child.before + child.after)

    return child, say


def test_put_it_next_to_it_asks_next_to_which_and_never_picks_up_the_answer(tmp_path):
    # chat seed 8: a red key, a red box, a grey box, a purple key and a yellow key
    child, say = _chat(tmp_path, 8)
    assert "I picked up the purple key." in say("pick up the purple key")
    asked = say("put it next to it", r"Next to which object\?[^\n]*\s*" + YOU)
    assert "I am not carrying" not in asked
    done = say("the red box")
    assert "I put the purple key next to the red box." in done and "I picked up the red box" not in done
    child.close(force=True)


def test_a_correction_after_go_to_goes_to_the_other_object_in_the_same_scene(tmp_path):
    # chat seed 5: a blue, a yellow and a grey ball; a random pick is said with the way to change it
    child, say = _chat(tmp_path, 5, strategy="r")
    went = say("go to the ball", r"to change it\.[\s\S]*?" + YOU)
    first = re.search(r"I went to the (\w+) ball", went).group(1)
    other = next(c for c in ("blue", "yellow", "grey") if c != first)
    again = say(f"no, the {other} one")
    assert f"I went to the {other} ball." in again and "I picked up" not in again
    assert not re.search(r"scene \d+\n", again)  # the same scene, drawn again where the robot went ("scene N, now")
    child.close(force=True)


def test_what_was_picked_up_can_be_dropped_at_the_next_prompt(tmp_path):
    child, say = _chat(tmp_path, 22)
    assert "I picked up the purple ball." in say("pick up the purple ball")
    dropped = say("drop it")
    assert "I put the purple ball down." in dropped and "not carrying" not in dropped
    assert "I am not carrying anything." in say("drop it")  # nothing held now: said, nothing counted
    child.close(force=True)


def test_an_answer_by_place_to_a_colour_question(tmp_path):
    # chat seed 5: the blue ball is the leftmost (column 1)
    child, say = _chat(tmp_path, 5)
    say("pick up the ball", QUESTION)
    picked = say("the one on the left")
    assert "I picked up the blue ball." in picked and "can't tell where" not in picked
    child.close(force=True)


def test_help_lists_every_verb_places_and_corrections(tmp_path):
    child, say = _chat(tmp_path, 5)
    shown = say("help")
    for example in (
        "pick up the ball",
        "go to the blue box",
        "put the red ball next to the box",
        "drop it",
        "on your left",
        "no, the blue one",
        "neither",
    ):
        assert example in shown, example
    child.close(force=True)
