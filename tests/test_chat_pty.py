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
    env = {**os.environ, "NO_COLOR": "1", "COLUMNS": "160", "LINES": "50", "HF_HUB_OFFLINE": "1",
           "ROBOTASK_PROFILES": str(tmp_path / "profiles")}
    # seed 22: the first scene holds a red, a blue and a purple ball, and no yellow one
    child = pexpect.spawn(sys.executable, ["-m", "robotask.cli", "chat", "--user", "pat", "--seed", "22",
                                           "--strategy", "r"], env=env, encoding="utf-8", timeout=60,
                          dimensions=(50, 160))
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

    chat.say("pick up the ball")  # a random pick, read back for confirmation
    picked = chat.expect(r"Is that the one you wanted\? \(Enter accepts, or say which one\)\s*" + YOU)
    assert "candidates: blue ball, purple ball, red ball" in picked

    chat.say("no, the yellow one")  # a correction naming an absent object: said so, then a question
    asked = chat.expect(r"Which colour would you like: \w+ or \w+\?\s*" + YOU)
    assert "I can't see a yellow ball here." in asked and "put the" in asked and "⊖" in asked

    chat.say("")  # an empty Enter asks again without using a try
    chat.expect(r"Which colour would you like: \w+ or \w+\?\s*" + YOU)
    chat.say("green")  # an answer that fits no option: which options there are
    again = chat.expect(r"Which colour would you like: (\w+) or (\w+)\?\s*" + YOU)
    assert "There is no green one among them." in again
    options = re.findall(r"Which colour would you like: (\w+) or (\w+)\?", again)[-1]

    chat.say(options[0])  # the right answer: picked, profile saved, a new scene
    done = chat.expect(YOU)
    assert f"I picked up the {options[0]} ball." in done and "(profile saved)" in done
    assert len(SCENE.findall(done)) == 1

    chat.say("help")
    shown = chat.expect(YOU)
    assert "Commands: new" in shown and "quit" in shown and not SCENE.search(shown)

    chat.say("new")
    assert len(SCENE.findall(chat.expect(YOU))) == 1

    chat.say("quit")
    assert "bye." in chat.expect(r"bye\.")

    lines = [line.rstrip() for line in chat.transcript().splitlines() if line.strip()]
    repeats = [a for a, b in zip(lines, lines[1:]) if a == b and not set(a) <= set("█ 0123456789")]
    assert not repeats, f"printed twice in a row: {repeats}"
