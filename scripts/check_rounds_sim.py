#!/usr/bin/env python3
"""The accurate check and its corrected rounds, replayed on a pair of whole key slices.

usage: check_rounds_sim.py OUT [--rounds R] [--candidates C] [--stop-on-no-gain]

OUT is a `keylight_bench_planner --out` folder: its NAME_slice_simplified.json and
NAME_slice_accurate.json hold C_key at every node of both planners' slices (the
simplified side searches every node there). For each volume this plays the rule of
key_search.cpp with the accurate slice standing in for the accurate evaluations: the 6
best simplified local maxima (8-neighbourhood), the best of them by the accurate values,
the steepest ascent, then R rounds of: fit log(accurate / simplified) = c0 + c . l over
the nodes checked so far (ridge 1e-3 on c), rank the simplified maxima by the corrected
values, take the C best not yet checked, climb from the best of them when it beats the
best so far. --stop-on-no-gain ends the rounds at the first one whose candidates do not
beat the best (the variant docs/accuracy.md, "The corrected rounds", says misses
chest_ct_lidc). Prints the key, its angle to the accurate maximum, the regret and the
number of accurate evaluations, for the check alone and with the rounds.
"""
import argparse
import glob
import json
import math
import os

import numpy as np


def load(path):
    j = json.load(open(path))
    return j, np.array(j["key"], dtype=np.float64)


def replay(simp_path, acc_path, rounds, candidates, stop_on_no_gain, check=6, max_climb=16):
    js, S = load(simp_path)
    _, A = load(acc_path)
    nl, nb, step = js["lon_count"], js["lat_count"], math.radians(js["step_deg"])

    def node(i):
        return (i % nl) * step, (i // nl) * step

    def eye(i):
        lon, lat = node(i)
        return np.array([math.sin(lat) * math.cos(lon), math.sin(lat) * math.sin(lon), math.cos(lat)])

    def canon(i):  # the pole row is one direction
        return 0 if i // nl == 0 else i

    def neighbours(i, with_pole_ring):
        a, b = i % nl, i // nl
        out = [(b + db) * nl + a + da for db in (-1, 0, 1) for da in (-1, 0, 1)
               if (da or db) and 0 <= b + db < nb and 0 <= a + da < nl]
        if with_pole_ring and b == 0:
            out += [nl + u for u in range(0, nl, max(1, nl // 8))] + [nl + nl - 1]
        return out

    def maxima(v):
        out = [i for i in range(len(v)) if all(v[j] <= v[i] for j in neighbours(i, False))]
        return sorted(out, key=lambda i: (-v[i], i))

    done = set()

    def better(a, b):
        return A[a] > A[b] or (A[a] == A[b] and a < b)

    def climb(best):
        for _ in range(max_climb):
            nbs = [canon(n) for n in neighbours(best, True)]
            done.update(nbs)
            nxt = best
            for n in nbs:
                if better(n, nxt):
                    nxt = n
            if nxt == best:
                break
            best = nxt
        return best

    first = [canon(m) for m in maxima(S)[:check]]
    done.update(first)
    best = min(first, key=lambda c: (-A[c], c))
    best = climb(best)
    alone = (best, len(done))
    for _ in range(rounds):
        pts = sorted(i for i in done if S[i] > 0 and A[i] > 0)
        if len(pts) < 4:
            break
        X = np.array([np.concatenate(([1.0], eye(i))) for i in pts])
        y = np.array([math.log(A[i] / S[i]) for i in pts])
        c = np.linalg.solve(X.T @ X + 1e-3 * np.diag([0, 1, 1, 1]), X.T @ y)
        E = np.array([np.concatenate(([1.0], eye(i))) for i in range(len(S))])
        fresh = []
        for m in maxima(S * np.exp(E @ c)):
            if len(fresh) >= candidates:
                break
            if canon(m) not in done and canon(m) not in fresh:
                fresh.append(canon(m))
        if not fresh:
            break
        done.update(fresh)
        round_best = min(fresh, key=lambda f: (-A[f], f))
        if better(round_best, best):
            best = climb(round_best)
        elif stop_on_no_gain:
            break
    amax = int(np.argmax(A))

    def summary(b, evaluations):
        angle = math.degrees(math.acos(min(1.0, float(eye(b) @ eye(amax)))))
        lon, lat = (round(math.degrees(x), 1) for x in node(b))
        return f"({lon}, {lat}) {angle:.1f} deg, regret {100 * (1 - A[b] / A[amax]):.2f} %, {evaluations} evaluations"

    return summary(*alone), summary(best, len(done))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--candidates", type=int, default=3)
    ap.add_argument("--stop-on-no-gain", action="store_true")
    args = ap.parse_args()
    for sp in sorted(glob.glob(os.path.join(args.out, "*_slice_simplified.json"))):
        name = os.path.basename(sp).replace("_slice_simplified.json", "")
        alone, rounds = replay(sp, sp.replace("simplified", "accurate"), args.rounds, args.candidates, args.stop_on_no_gain)
        print(f"{name}: check alone {alone}; with the rounds {rounds}")
