"""Session 2026-12-25 (thirteenth): put item's stabilizing hand against the expert in the same
episodes. For each episode of the given episodes.jsonl files, the expert is run on the same seed and
acting arm, and the policy's first three stabilizing moves are compared with the expert's (its
start-noise move left out): position error in voxels (16 mm), per axis, and the grasp angle.

    python runs/exp/s15_stab_moves.py DIR/episodes.jsonl [...]

Moves 1-2 are the pre-grasp pose and the grasp; the policy of an ``arrivals="keep"`` config makes a
"close here" call the expert does not, so its move 3 is not the expert's pull.
"""

import json,sys,glob,collections
import numpy as np
from bimanual import _native
from bimanual_policies import labels
files = sys.argv[1:]
rows=[]
for f in files:
    for line in open(f):
        ep=json.loads(line)
        ac=ep['acting_arm']; st='right' if ac=='left' else 'left'; k=0 if st=='left' else 9
        sim=_native.Sim('put_item_in_drawer'); sim.reset(ep['seed'], ac)
        exp=[]
        while (a:=sim.expert_action()) is not None and len(exp)<12:
            prev=sim
            sim.step(a); exp.append(np.asarray(a[k:k+9]))
        # expert stab moves: distinct targets after the noise move
        em=[]
        for a in exp:
            if not em or np.linalg.norm(a[:3]-em[-1][:3])>1e-4 or a[7]!=em[-1][7]: em.append(a)
        em=em[1:4]  # drop home/noise: first distinct is noise
        pm=[np.r_[t[st]['target'],float(t[st]['gripper_open'])] for t in ep['trace'] if t[st]['outcome']!='already_there']
        pm=pm[:3]
        for i,(p,e) in enumerate(zip(pm,em)):
            dpos=np.linalg.norm(p[:3]-e[:3])/0.016
            drot=labels.grasp_angle_between(p[3:7],e[3:7])
            rows.append((i,dpos,drot,p[7]==e[7],*((p[:3]-e[:3])/0.016)))
r=np.array(rows,dtype=float)
for i in range(3):
    m=r[r[:,0]==i]
    print(f"stab move {i+1}: n={len(m)} pos err vox median {np.median(m[:,1]):.2f}, within 1 vox {np.mean(m[:,1]<1):.2f}, within 2 {np.mean(m[:,1]<2):.2f}; rot err median {np.median(m[:,2]):.1f} deg, within 10 {np.mean(m[:,2]<10):.2f}; gripper right {np.mean(m[:,3]):.2f}")
for i in range(2):
    m=r[r[:,0]==i]
    print(f"move {i+1} per-axis |err| vox median x {np.median(abs(m[:,4])):.2f} y {np.median(abs(m[:,5])):.2f} z {np.median(abs(m[:,6])):.2f}; mean signed x {np.mean(m[:,4]):.2f} y {np.mean(m[:,5]):.2f} z {np.mean(m[:,6]):.2f}")
