#!/usr/bin/env bash
# Every figure quoted in the README, in one run (about three hours on a 2-core CPU). Output: stdout.
set -euo pipefail
cd "$(dirname "$0")/.."
for w in two three; do
    echo "== value functions, $w-attribute world"; python bench/values.py --world "$w" --episodes 1000
    for r in 8 12; do echo "== value functions, $w-attribute world, room $r"; python bench/values.py --world "$w" --room "$r" --episodes 1000; done
    echo "== value functions, $w-attribute world, room 16"; python bench/values.py --world "$w" --room 16 --episodes 1000 --skip-base
    echo "== translator, $w-attribute world"; python bench/translator.py --world "$w"
done
echo "== translator, the frozen outside set"; python bench/translator.py --outside
echo "== translator, understood at once, per blind batch"; python bench/understood.py
echo "== translator, every agreement threshold on the blind batches 7-18, and on 18"
python bench/translator.py --outside --agreement $(for b in $(seq 7 18); do echo --batch "$b"; done); python bench/translator.py --outside --agreement --batch 18
echo "== start-up (--help, say)"; python bench/say.py
echo "== deferred imports, each with the time it saves (docs/imports.md)"; python bench/deferred_imports.py --write
echo "== cold starts against their floors, both backends"; python bench/cold_start.py --pairs 7
echo "== warm speed of both backends"; python bench/backends.py
echo "== say without --seed: scenes that hold what the words mean"; python bench/say_scene.py --requests 200 --seed 0
echo "== BabyAI's single-room levels, from the agent's views"; robotask babyai --all --one-room --episodes 1000 --seed 20261217 --json runs/babyai.json --plots runs/babyai
echo "== BabyAI's single-room levels, reading the whole grid"; robotask babyai --all --observe grid --episodes 100 --seed 5000
echo "== every BabyAI level, from the agent's views (docs/babyai.md)"; robotask babyai --all --episodes 200 --seed 24000000 --json runs/babyai-all.json && python bench/babyai_table.py runs/babyai-all.json
echo "== every BabyAI level, fresh seeds"; robotask babyai --all --episodes 200 --seed 26000000 --json runs/babyai-all-fresh.json && python bench/babyai_table.py runs/babyai-all-fresh.json
echo "== every BabyAI level, the fresh seeds of the figures before these"; robotask babyai --all --episodes 200 --seed 25000000 --json runs/babyai-all-fresh-25.json
echo "== the Debug variants"; robotask babyai --all --strict --episodes 20 --seed 24000000
echo "== the door reader, trained again from its seed (docs/reproducing.md)"; robotask train doors --world two --out runs/doors-two --overwrite && cmp runs/doors-two/doors.safetensors models/doors-two/doors.safetensors
echo "== decisions in a single room and in a 22x22 maze"; python bench/policy.py --level OneRoomS20 --episodes 100; python bench/policy.py --level GoToObjMaze --episodes 50
echo "== evaluation speed"; python bench/eval_speed.py --episodes 100 --runs 2
echo "== evaluation targets"
robotask eval --world two --strategy baseline --strategy q --setting random --setting 2 --episodes 100 --runs 10 --json runs/eval-two.json
robotask eval --world three --strategy baseline --strategy q --setting random --setting 2 --episodes 100 --runs 10 --json runs/eval-three.json
robotask eval --world two --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --episodes 100 --runs 10 --json runs/eval-upq.json
robotask eval --world two --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --episodes 100 --runs 10 --picks say --json runs/eval-upq-say.json
robotask eval --world two --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --rule risk --episodes 100 --runs 10 --json runs/eval-upq-risk.json
robotask eval --world two --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --translator --episodes 100 --runs 10 --json runs/eval-upq-t5.json
robotask eval --world two --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --translator --outside-phrasing --episodes 100 --runs 3 --json runs/eval-upq-outside.json
robotask eval --verb go-to --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --episodes 100 --runs 10 --json runs/eval-upq-go-to.json
robotask eval --room 8 --distractors 8 --strategy baseline --strategy q --setting 2 --episodes 100 --runs 10 --json runs/eval-room8.json
robotask eval --room 8 --distractors 8 --strategy up+q --setting 2 --colour-dist skewed --type-dist skewed --episodes 100 --runs 10 --json runs/eval-room8-upq.json
echo "== the whole thesis suite, 10 runs"; time robotask eval --suite thesis --runs 10 --out runs/eval-report > /dev/null
echo "== preferences beyond the thesis"; time robotask eval --suite beyond --runs 10 --episodes 100 --seed 99 --out runs/eval-beyond > /dev/null
cat runs/eval-beyond/report.md
