"""Build the MJCF that franka-sim loads (through ``$FR3_MJCF``) from the FR3 URDF it ships.

Run with the simulator's own Python (``tools/franka_sim.sh install`` does)::

    python tools/franka_sim_mjcf.py OUT.xml

franka-sim otherwise fetches MuJoCo Menagerie's ``franka_fr3_v2`` over the
network at start-up. This builds an equivalent, offline, from
``franka_sim/models/fr3.urdf`` (franka_description's FR3, the model the
simulator also serves to clients through GetRobotModel):

- visual and collision meshes are stripped (no mesh files are shipped; the
  simulator's self-collision reflex is then off, it keys on ``*_collision``
  geoms);
- URDF ``<dynamics damping friction>`` become MuJoCo ``damping`` and
  ``frictionloss`` (MuJoCo's URDF import);
- every joint gets an armature (reflected motor inertia) of ``ARMATURE``,
  the value of Menagerie's ``franka_fr3_v2/fr3v2.xml`` (default class
  ``fr3v2``: ``armature="0.195"``), the model franka-sim uses by default.
  Without it franka-sim's idle position servo (kp up to 4500 N m/rad, kd up to
  450 N m s/rad, explicit, 1 ms step) is unstable on the light wrist: kd dt / I
  is far above 2 for joint 7 (I about 1e-3 kg m^2).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import franka_sim
import mujoco

#: Reflected motor inertia per joint, kg m^2: Menagerie franka_fr3_v2 (fr3v2.xml).
ARMATURE = 0.195


def build(out: Path) -> Path:
    urdf = Path(franka_sim.__file__).resolve().parent / "models" / "fr3.urdf"
    robot = ET.parse(urdf).getroot()
    for link in robot.iter("link"):
        for tag in ("visual", "collision"):
            for elem in link.findall(tag):
                link.remove(elem)
    extension = ET.SubElement(robot, "mujoco")
    ET.SubElement(extension, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false")
    model = mujoco.MjModel.from_xml_string(ET.tostring(robot, encoding="unicode"))
    out.parent.mkdir(parents=True, exist_ok=True)
    mujoco.mj_saveLastXML(str(out), model)
    mjcf = ET.parse(out)
    joints = [j for j in mjcf.getroot().iter("joint") if j.get("name", "").startswith("joint")]
    if len(joints) != 7:
        raise SystemExit(f"expected 7 arm joints in {urdf}, found {len(joints)}")
    for joint in joints:
        joint.set("armature", repr(ARMATURE))
    mjcf.write(out)
    mujoco.MjModel.from_xml_path(str(out))  # it compiles
    return out


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: franka_sim_mjcf.py OUT.xml")
    print(build(Path(sys.argv[1])))
