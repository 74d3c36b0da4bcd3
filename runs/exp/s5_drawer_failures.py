"""Session 2026-12-24 (third): open_drawer failures by kind from the test traces of a run (an ad-hoc probe, kept as the record).

    python runs/exp/s5_drawer_failures.py RUN open_drawer [v]

"skipclose": the acting hand went to a pose with open fingers, then (from there, 3 cm or more away)
closed: it pulled without closing at the handle. The last column: which arm the failure names.
"""
import json, sys, collections
import numpy as np
sys.path.insert(0,'policies')
from bimanual_policies import moves as M
run, task = sys.argv[1], sys.argv[2]
home=M.home_poses(task)
C=collections.Counter()
def f(m): return f"({m.position[0]:.2f},{m.position[1]:.2f},{m.position[2]:.2f}){'o' if m.gripper_open else 'C'}{m.outcome[:3]}"
for s in [88,89,90,91]:
  for l in open(f'{run}/eval_{task}_seed{s}/episodes.jsonl'):
    p=json.loads(l)
    act=p['acting_arm']; stab='right' if act=='left' else 'left'
    am=M.arm_moves(p['trace'],act,home[act]); sm=M.arm_moves(p['trace'],stab,home[stab])
    low=[m for m in am if m.position[2]<0.25]
    sig=''.join('o' if m.gripper_open else 'C' for m in low)
    skip = 'ooC' in sig and 'oC' not in sig.replace('ooC','')  # crude
    kind = 'skipclose' if any(low[i].gripper_open and low[i-1].gripper_open and not low[i+1].gripper_open and np.linalg.norm(low[i].position-low[i+1].position)>0.03 for i in range(1,len(low)-1)) else '-'
    r=p['failure_reason']; who = 'act' if r.startswith(act) else ('stab' if r.startswith(stab) else 'timeout' if 'not solved' in r else r[:10])
    C[(p['success'], kind, who)]+=1
    if not p['success'] and len(sys.argv)>3: print(s,p['episode'],who,r[r.find(':')+1:][:50],'| act', ' '.join(f(m) for m in low[-5:]), '| stab', ' '.join(f(m) for m in sm[-2:]))
for k,v in sorted(C.items()): print(v,k)
