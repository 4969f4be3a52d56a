#!/usr/bin/env python3
"""Routes on generated trusses: how often `trussclimb route` finds a route, and whether every
route it finds passes physics.

For each robot, N seeded trusses from tools/gen_trusses.py (Climbot-6D on towers,
Climbot-5D on bridges; random panel sizes, member sizes and rolls), each with its start
footholds S_A, S_B and a goal member drawn from the same seed. Each pair is routed with the
default limits and --verify; where that finds no route, a long search (more moves and
states) says whether the pair is connected at all. Reported per robot: the connected pairs,
the share of them that the default search routes, and how many of its routes pass physics
(0 contacts, 0 UNSAFE).

Usage: python3 tools/route-campaign.py --bin target/release/trussclimb [--pairs 40]
           [--out campaign.jsonl] [--jobs 2] [--timeout 300]
A run that times out counts as neither connected nor routed (listed as an error).
"""
import argparse
import concurrent.futures
import json
import os
import random
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def generate(kind, seed, path):
    robot = "climbot6d" if kind == "tower" else "climbot5d"
    subprocess.run([sys.executable, os.path.join(HERE, "gen_trusses.py"), f"--{kind}",
                    "--seed", str(seed), "--footholds", "--robot", robot, "--out", path],
                   check=True, stdout=subprocess.DEVNULL)
    with open(path) as f:
        return re.findall(r'^\[\[members\]\]\nid = "([^"]+)"', f.read(), re.M)


def route(binary, world, goal, extra, timeout):
    cmd = [binary, "route", world, "--start", "S_A,S_B", "--goal", goal, "--json"] + extra
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"code": None, "doc": None, "stderr": "timeout"}
    doc = None
    try:
        doc = json.loads(p.stdout) if p.stdout.strip() else None
    except json.JSONDecodeError:
        pass
    return {"code": p.returncode, "doc": doc, "stderr": p.stderr[-400:]}


def one(args, kind, seed, tmp):
    world = os.path.join(tmp, f"{kind}-{seed}.toml")
    members = generate(kind, seed, world)
    goal = random.Random(seed).choice(members)
    rec = os.path.join(tmp, f"{kind}-{seed}.mcap")
    r = route(args.bin, world, goal, ["--seed", str(seed), "--verify", "--record", rec],
              args.timeout)
    out = {"kind": kind, "seed": seed, "goal": goal, "code": r["code"]}
    if r["doc"] and r["doc"].get("ok"):
        out["moves"] = len(r["doc"]["moves"])
        out["planning_time_s"] = r["doc"]["stats"]["planning_time_s"]
        out["verified"] = bool(r["doc"].get("verify", {}).get("pass"))
        out["connected"] = True
    else:
        out["error"] = (r["doc"] or {}).get("error") or r["stderr"]
        if r["code"] == 1:
            long = route(args.bin, world, goal, ["--seed", str(seed), "--max-moves", "60",
                                                 "--max-states", "2000000"], args.timeout)
            out["connected"] = bool(long["doc"] and long["doc"].get("ok"))
        else:
            out["connected"] = None
    if os.path.exists(rec):
        os.remove(rec)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default="target/release/trussclimb")
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument("--out", default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=300, help="seconds per route run")
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp, \
            concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        jobs = [pool.submit(one, args, kind, seed, tmp)
                for kind in ("tower", "bridge") for seed in range(1, args.pairs + 1)]
        for j in concurrent.futures.as_completed(jobs):
            r = j.result()
            results.append(r)
            print(json.dumps(r), flush=True)
    if args.out:
        with open(args.out + ".tmp", "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in results)
        os.replace(args.out + ".tmp", args.out)
    for kind in ("tower", "bridge"):
        rs = [r for r in results if r["kind"] == kind]
        connected = [r for r in rs if r["connected"]]
        found = [r for r in connected if "moves" in r]
        verified = [r for r in found if r["verified"]]
        bad = [r for r in rs if r["connected"] is None]
        results.sort(key=lambda r: (r["kind"], r["seed"]))
        share = 100.0 * len(found) / len(connected) if connected else 0.0
        print(f"{kind}: {len(rs)} pairs, {len(connected)} connected, {len(found)} routed "
              f"({share:.1f} %), {len(verified)} of them pass physics; {len(bad)} errors; "
              f"moves {sorted(r['moves'] for r in found)}")


if __name__ == "__main__":
    main()
