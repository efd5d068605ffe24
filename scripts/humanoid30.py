#!/usr/bin/env python3
"""Write a 30-DoF humanoid URDF of adult size (ours, held out: nothing shipped is like it).

    python3 scripts/humanoid30.py OUT.urdf [--height 1.75]

Pelvis as the static base; a spherical waist and neck; spherical shoulders and hips; one-axis
elbows and knees; two-axis wrists and ankles (pitch, then roll, on a small link between):
3 + 3 + 2·(3 + 1 + 2) + 2·(3 + 1 + 2) = 30 DoFs. Segments are capsules (limbs), boxes (pelvis,
chest, hands, feet) and a sphere (head); their lengths are fractions of the height that we chose
to look like an adult (not taken from an anthropometric table). Inertials are solid shapes of a
75 kg body split roughly as people are. Written once before the first exploration of it, and
not changed to make one pass.
"""
import argparse


def inertial(mass, xyz="0 0 0"):
    i = max(mass * 0.004, 1e-4)
    return (f'<inertial><origin xyz="{xyz}"/><mass value="{mass:.3f}"/>'
            f'<inertia ixx="{i:.5f}" iyy="{i:.5f}" izz="{i:.5f}" ixy="0" ixz="0" iyz="0"/></inertial>')


def link(name, mass=None, geometry=None, origin="0 0 0", rpy="0 0 0"):
    body = ""
    if mass is not None:
        body += inertial(mass, origin)
    if geometry:
        body += f'<collision><origin xyz="{origin}" rpy="{rpy}"/><geometry>{geometry}</geometry></collision>'
    return f'  <link name="{name}">{body}</link>\n'


def joint(name, kind, parent, child, xyz, axis="1 0 0", lower=-1.5, upper=1.5):
    lim = "" if kind in ("spherical", "fixed") else (
        f'<axis xyz="{axis}"/><limit lower="{lower}" upper="{upper}" effort="100" velocity="2.0"/>')
    return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/>{lim}</joint>\n')


def capsule(r, length):
    return f'<capsule radius="{r:.3f}" length="{length:.3f}"/>'


def box(x, y, z):
    return f'<box size="{x:.3f} {y:.3f} {z:.3f}"/>'


def humanoid(h):
    out = ['<?xml version="1.0"?>\n<robot name="humanoid30">\n']
    pelvis_h, chest_h = 0.10 * h, 0.26 * h
    out.append(link("pelvis", 11.0, box(0.18 * h, 0.11 * h, pelvis_h)))
    # waist (3) to the chest
    out.append(link("chest", 26.0, box(0.19 * h, 0.12 * h, chest_h), f"0 0 {chest_h / 2:.3f}"))
    out.append(joint("waist", "spherical", "pelvis", "chest", f"0 0 {pelvis_h / 2:.3f}"))
    # neck (3) to the head
    head_r = 0.065 * h
    out.append(link("head", 5.0, f'<sphere radius="{head_r:.3f}"/>', f"0 0 {head_r + 0.03 * h:.3f}"))
    out.append(joint("neck", "spherical", "chest", "head", f"0 0 {chest_h:.3f}"))
    for side, s in (("l", 1), ("r", -1)):
        # arm: shoulder (3), elbow (1), wrist pitch and roll (2)
        ua, fa, hand = 0.17 * h, 0.15 * h, 0.10 * h
        out.append(link(f"{side}_upper_arm", 2.0, capsule(0.025 * h, ua - 0.05 * h), f"0 0 {-ua / 2:.3f}"))
        out.append(joint(f"{side}_shoulder", "spherical", "chest", f"{side}_upper_arm",
                         f"0 {s * 0.12 * h:.3f} {chest_h - 0.03 * h:.3f}"))
        out.append(link(f"{side}_forearm", 1.5, capsule(0.021 * h, fa - 0.04 * h), f"0 0 {-fa / 2:.3f}"))
        out.append(joint(f"{side}_elbow", "revolute", f"{side}_upper_arm", f"{side}_forearm",
                         f"0 0 {-ua:.3f}", "0 1 0", -2.4, 0.0))
        out.append(link(f"{side}_wrist"))
        out.append(joint(f"{side}_wrist_pitch", "revolute", f"{side}_forearm", f"{side}_wrist",
                         f"0 0 {-fa:.3f}", "0 1 0", -1.2, 1.2))
        out.append(link(f"{side}_hand", 0.5, box(0.05 * h, 0.025 * h, hand), f"0 0 {-hand / 2:.3f}"))
        out.append(joint(f"{side}_wrist_roll", "revolute", f"{side}_wrist", f"{side}_hand",
                         "0 0 0", "1 0 0", -0.6, 0.6))
        # leg: hip (3), knee (1), ankle pitch and roll (2)
        th, sh = 0.245 * h, 0.245 * h
        out.append(link(f"{side}_thigh", 8.0, capsule(0.04 * h, th - 0.08 * h), f"0 0 {-th / 2:.3f}"))
        out.append(joint(f"{side}_hip", "spherical", "pelvis", f"{side}_thigh",
                         f"0 {s * 0.055 * h:.3f} {-pelvis_h / 2:.3f}"))
        out.append(link(f"{side}_shank", 3.5, capsule(0.03 * h, sh - 0.06 * h), f"0 0 {-sh / 2:.3f}"))
        out.append(joint(f"{side}_knee", "revolute", f"{side}_thigh", f"{side}_shank",
                         f"0 0 {-th:.3f}", "0 1 0", 0.0, 2.4))
        out.append(link(f"{side}_ankle"))
        out.append(joint(f"{side}_ankle_pitch", "revolute", f"{side}_shank", f"{side}_ankle",
                         f"0 0 {-sh:.3f}", "0 1 0", -0.8, 0.8))
        out.append(link(f"{side}_foot", 1.0, box(0.15 * h, 0.055 * h, 0.04 * h),
                        f"{0.04 * h:.3f} 0 {-0.03 * h:.3f}"))
        out.append(joint(f"{side}_ankle_roll", "revolute", f"{side}_ankle", f"{side}_foot",
                         "0 0 0", "1 0 0", -0.5, 0.5))
    out.append("</robot>\n")
    return "".join(out)


def main():
    a = argparse.ArgumentParser()
    a.add_argument("out")
    a.add_argument("--height", type=float, default=1.75)
    args = a.parse_args()
    with open(args.out, "w") as f:
        f.write(humanoid(args.height))


if __name__ == "__main__":
    main()
