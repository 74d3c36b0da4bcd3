"""Counts the test episodes with runs of idle steps (both arms already_there) in a run's eval_*_seed* traces:
    python runs/exp/s10_idle.py results/cpu-encoded/100/put_item_in_drawer/none/seed0 ..."""
import json, sys, glob, collections
for run in sys.argv[1:]:
    stats = collections.Counter(); tail = []
    for f in sorted(glob.glob(f"{run}/eval_*_seed*/episodes.jsonl")):
        if "hold-current" in f: continue
        for line in open(f):
            r = json.loads(line)
            tr = r["trace"]
            idle = [all(tr[i][a]["outcome"] == "already_there" for a in ("left", "right")) for i in range(len(tr))]
            # longest run of consecutive idle steps
            best = cur = 0
            first_dead = None
            for i, x in enumerate(idle):
                cur = cur + 1 if x else 0
                if cur >= 2 and first_dead is None: first_dead = i
                best = max(best, cur)
            stats["episodes"] += 1
            stats[r["outcome"]] += 1
            if best >= 2:
                stats["with >=2 idle steps in a row"] += 1
                stats[f"  ... and {r['outcome']}"] += 1
            if best >= 4:
                stats["with >=4 idle in a row"] += 1
                stats[f"  ...4 and {r['outcome']}"] += 1
    print(run); [print("  ", k, v) for k, v in stats.items()]
