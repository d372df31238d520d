#!/bin/bash
mkdir -p /tmp/ab
cd /tmp
for t in A B; do PYTHONPATH=/tmp/tree$t/src /work/main/.venv/bin/python -m pomrl.bench --only mcts --quick > /dev/null 2>&1; done  # warm numba caches
for i in 1 2 3; do
  for t in A B; do
    PYTHONPATH=/tmp/tree$t/src /work/main/.venv/bin/python -m pomrl.bench --only mcts --json /tmp/ab/${t}_$i.json > /tmp/ab/${t}_$i.txt 2>&1
  done
done
/work/main/.venv/bin/python - <<'P'
import json
for k in ["mcts_move_ms_75","mcts_move_ms_150","mcts_playouts_ms_75","mcts_move_ms_75_safe","mcts_move_ms_75_learned"]:
    row=[]
    for t in "AB":
        vals=[]
        for i in (1,2,3):
            d=json.load(open(f"/tmp/ab/{t}_{i}.json"))
            d=d.get("figures",d)
            v=d[k]["value"] if isinstance(d[k],dict) else d[k]
            vals.append(v)
        row.append(vals)
    print(k, "A", ["%.3f"%v for v in row[0]], "B", ["%.3f"%v for v in row[1]])
P
