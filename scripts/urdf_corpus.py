#!/usr/bin/env python3
"""Real robots' URDFs against `hexskin explore` (issue 25's corpus).

Downloads the `pybullet` wheel from PyPI (it ships `pybullet_data`: URDFs of real robots with
their STL/OBJ meshes), unpacks the robots listed below into a work folder (nothing is
committed), and runs `hexskin explore --robot FILE --no-smm --json` on each with a time limit.
Then `hexskin run` of a scenario holding only the robot, 1 s simulated (organized or not), and
`hexskin skin --json` (patches, interfaces, the most cells nearest one interface). Prints one
Markdown table row per robot: whether it loads, the skin's cells, whether every cell
streamed, the tree against the URDF (judged on the DoFs the skin can observe), the DoFs it
cannot (by reason), links left without a cell, and the first line of any error.

    python3 scripts/urdf_corpus.py [--hexskin target/release/hexskin] [--work /tmp/hexskin-corpus]
                                   [--timeout 600] [--json results.json]

The list was fixed before the first run (arms, quadrupeds, a humanoid, grippers, mobile bases,
simple chains); it is not edited to make runs pass.
"""
import argparse, json, os, subprocess, sys, time, zipfile, glob

ROBOTS = [
    ("arm", "franka_panda/panda.urdf"),
    ("arm", "kuka_iiwa/model.urdf"),
    ("arm", "xarm/xarm6_robot.urdf"),
    ("arm + gripper", "xarm/xarm6_with_gripper.urdf"),
    ("quadruped", "a1/a1.urdf"),
    ("quadruped", "aliengo/aliengo.urdf"),
    ("quadruped", "laikago/laikago_toes_zup.urdf"),
    ("quadruped", "mini_cheetah/mini_cheetah.urdf"),
    ("quadruped", "quadruped/minitaur.urdf"),
    ("quadruped", "quadruped/spirit40.urdf"),
    ("quadruped", "quadruped/vision60.urdf"),
    ("humanoid", "humanoid/humanoid.urdf"),
    ("biped", "biped/biped2d_pybullet.urdf"),
    ("gripper", "pr2_gripper.urdf"),
    ("gripper finger", "gripper/wsg50_one_motor_gripper_left_finger.urdf"),
    ("mobile base", "husky/husky.urdf"),
    ("mobile base", "racecar/racecar.urdf"),
    ("toy robot", "r2d2.urdf"),
    ("cart-pole", "cartpole.urdf"),
    ("chain", "pendulum5.urdf"),
    ("chain", "TwoJointRobot_w_fixedJoints.urdf"),
]


def fetch(work):
    data = os.path.join(work, "pybullet_data")
    if os.path.isdir(data):
        return data
    os.makedirs(work, exist_ok=True)
    subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:",
                    "--dest", work, "pybullet==3.2.7"], check=True)
    wheel = glob.glob(os.path.join(work, "pybullet-3.2.7-*.whl"))[0]
    with zipfile.ZipFile(wheel) as z:
        for n in z.namelist():
            if n.startswith("pybullet_data/") and "random_urdfs" not in n:
                z.extract(n, work)
    return data


def explore(hexskin, urdf, timeout):
    t0 = time.time()
    try:
        p = subprocess.run([hexskin, "explore", "--robot", urdf, "--no-smm", "--json"],
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"no answer within {timeout} s"}, time.time() - t0
    wall = time.time() - t0
    if p.returncode != 0:
        lines = [l for l in p.stderr.splitlines() if "error" in l] or p.stderr.splitlines() or ["?"]
        return {"error": lines[-1].replace("hexskin: error: ", ""), "code": p.returncode}, wall
    return json.loads(p.stdout), wall


def run_one_second(hexskin, urdf, work, timeout):
    """`hexskin run` of a scenario holding only the robot (its default skin), 1 s simulated."""
    name = os.path.splitext(os.path.basename(urdf))[0]
    scenario = os.path.join(work, "scenarios", name + ".toml")
    os.makedirs(os.path.dirname(scenario), exist_ok=True)
    with open(scenario, "w") as f:
        f.write(f'name = "corpus {name}"\n\n[robot]\nurdf = {json.dumps(urdf)}\n')
    try:
        p = subprocess.run([hexskin, "run", scenario, "--duration", "1", "--json"],
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"no answer within {timeout} s"
    if p.returncode != 0:
        lines = p.stderr.splitlines() or ["?"]
        return lines[-1].replace("hexskin: error: ", "")[:120]
    r = json.loads(p.stdout.splitlines()[-1])
    if r.get("organized"):
        return "ok, organized"
    return f"ran, NOT organized ({r.get('cells_without_id')} cells without ID)"


def skin(hexskin, urdf, timeout):
    """`hexskin skin --json`: the default skin's patches, interfaces and port load."""
    try:
        p = subprocess.run([hexskin, "skin", "--robot", urdf, "--json"],
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {}
    return json.loads(p.stdout) if p.returncode == 0 else {}


def main():
    a = argparse.ArgumentParser()
    a.add_argument("--hexskin", default="target/release/hexskin")
    a.add_argument("--work", default="/tmp/hexskin-corpus")
    a.add_argument("--timeout", type=float, default=600)
    a.add_argument("--json")
    args = a.parse_args()
    data = fetch(args.work)
    rows, results = [], []
    print("| robot | kind | loads | DoF | cells | patches | interfaces | most cells on one | all streamed | tree | unobservable DoFs | root has cells | uncovered links | explore wall s | run 1 s | error |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for kind, rel in ROBOTS:
        r, wall = explore(args.hexskin, os.path.join(data, rel), args.timeout)
        results.append({"robot": rel, "kind": kind, "wall_s": wall, **r})
        err = r.get("error")
        if err:
            if len(err) > 160:
                err = err[:157] + "…"
            print(f"| {rel} | {kind} | no | | | | | | | | | | | {wall:.1f} | | {err} |", flush=True)
            continue
        tree = "exact" if r.get("tree_correct") else ("wrong" if r.get("tree") else "none")
        unc = len(r.get("uncovered_links") or [])
        terr = r.get("tree_error") or ""
        ran = run_one_second(args.hexskin, os.path.join(data, rel), args.work, args.timeout)
        results[-1]["run_1s"] = ran
        sk = skin(args.hexskin, os.path.join(data, rel), args.timeout)
        results[-1]["skin"] = sk
        unobs = r.get("unobservable_dofs") or []
        kinds = {}
        for u in unobs:
            k = u["reason"].split(":")[0].split(" (")[0]
            kinds[k] = kinds.get(k, 0) + 1
        unobs_txt = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) or "0"
        print(f"| {rel} | {kind} | yes | {r.get('dof')} | {r.get('cells')} | {sk.get('patches')} | "
              f"{sk.get('interfaces')} | {sk.get('max_cells_served')} | "
              f"{'yes' if not r.get('cells_silent') else len(r['cells_silent'])} | {tree} | {unobs_txt} | "
              f"{r.get('root_has_cells')} | {unc} | {wall:.1f} | {ran} | {terr[:160]} |", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
