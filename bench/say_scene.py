"""How often a `say` without --seed meets a scene that holds an object the words fit: the answerable lines of the
outside set (each line's meaning, not its translation, judges the scene), drawn at random with replacement.

    python bench/say_scene.py --requests 200 --seed 0 [--draws 1]
"""

from __future__ import annotations

import argparse
import random

from robotask.core.artifacts import shipped_artifact
from robotask.core.expr import parse
from robotask.core.language.model import Translator
from robotask.core.language.outside import load, task_of
from robotask.core.resolve import matches
from robotask.core.spec import WorldSpec
from robotask.core.world import SCENE_DRAWS, PickupEnv, reset_to_a_scene_for


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--draws", type=int, default=SCENE_DRAWS, help="scenes tried per request (1: any scene, as before)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    # the answerable plain pickups (a place or another verb does not choose the scene)
    lines = [
        line
        for line in load()
        if not line.meaning.startswith("!")
        and line.meaning != "ANY"
        and task_of(line.meaning)[0] == "pick up"
        and task_of(line.meaning)[2] is None
    ]
    translators = {w: Translator.load(shipped_artifact("translator", w)) for w in ("two", "three")}
    envs = {w: PickupEnv(WorldSpec(w)) for w in ("two", "three")}
    met = 0
    for _ in range(args.requests):
        line = rng.choice(lines)
        tr = translators[line.world].translate(line.text)
        env = envs[line.world]
        reset_to_a_scene_for(env, tr.expression if tr.ok and not tr.no_preference else None, rng, args.draws)
        meaning = parse(line.meaning)
        met += any(matches(meaning, o.desc, env.voc) for o in env.objects())
    print(
        f"scenes holding an object the request means: {met} of {args.requests} ({met / args.requests:.1%}); "
        f"{len(lines)} answerable outside lines"
    )


if __name__ == "__main__":
    main()
