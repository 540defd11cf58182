#!/usr/bin/env python3
# Compares every loop closure of a `minemap slam` run (OUT/tracking.json, summary.loop_closures)
# with the recording's ground truth: how far apart the two frames truly are, and how far the
# verified loop transform is from the true one. Usage: scripts/loop-check.py RECORDING OUT
import json, math, sys
def qmul(a, b):
    ax, ay, az, aw = a; bx, by, bz, bw = b
    return (aw*bx + ax*bw + ay*bz - az*by, aw*by - ax*bz + ay*bw + az*bx,
            aw*bz + ax*by - ay*bx + az*bw, aw*bw - ax*bx - ay*by - az*bz)
def qinv(q): return (-q[0], -q[1], -q[2], q[3])
def qrot(q, v):
    p = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), qinv(q)); return p[:3]
def inv(T):
    q, t = T; qi = qinv(q); r = qrot(qi, t); return (qi, (-r[0], -r[1], -r[2]))
def mul(A, B):
    qa, ta = A; qb, tb = B; r = qrot(qa, tb); return (qmul(qa, qb), (r[0]+ta[0], r[1]+ta[1], r[2]+ta[2]))
def angle(q): return 2*math.degrees(math.acos(min(1.0, abs(q[3]))))
rec, run = sys.argv[1], sys.argv[2]
gt = [l.split() for l in open(rec + '/groundtruth.txt') if not l.startswith('#')]
def world_from_cam(i):
    v = [float(x) for x in gt[i][1:8]]; return ((v[3], v[4], v[5], v[6]), (v[0], v[1], v[2]))
d = json.load(open(run + '/tracking.json'))['summary']['loop_closures']
for c in d:
    i, j = c['frame'], c['loop_frame']
    truth = mul(inv(world_from_cam(i)), world_from_cam(j))  # current_from_loop
    v = c['current_from_loop']; est = ((v[3], v[4], v[5], v[6]), (v[0], v[1], v[2]))
    err = mul(inv(truth), est)
    gi, gj = world_from_cam(i)[1], world_from_cam(j)[1]
    print('frame %d -> %d: true distance %.2f m; loop transform error %.3f m %.2f deg; correction %.2f m %.2f deg' % (
        i, j, math.dist(gi, gj), math.hypot(*err[1]), angle(err[0]), c['correction_m'], c['correction_deg']))
