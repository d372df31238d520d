#!/bin/bash
cd /work/main
.venv/bin/python -m pomrl.bench --only sim,mcts,train --json /tmp/bench/run2.json > /tmp/bench/run2.txt 2>&1
cd /tmp
for i in 1 2; do
  for t in A C; do
    echo -n "$t $i " >> /tmp/bench/ab_k1.txt
    PYTHONPATH=/tmp/tree$t/src /work/main/.venv/bin/python -c "
from pomrl.a3c.benchmark import measure_fps
fps, per_cpu, demo, cfg = measure_fps(60, 'k=1', 'rollouts=75', 'workers=2', 'opp=static')
print(round(fps), round(demo))" >> /tmp/bench/ab_k1.txt 2>&1
  done
done
