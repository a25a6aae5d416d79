"""Serve franka-sim on 127.0.0.1 only, headless, without the gripper (run by tools/franka_sim.sh).

Needs ``$FR3_MJCF`` (the offline model built by ``franka_sim_mjcf.py``). SIGTERM
and SIGINT shut the server down through its own ``stop()``.
"""

from __future__ import annotations

import logging
import os
import signal
import sys

from franka_sim.franka_sim_server import FrankaSimServer


def main() -> None:
    if not os.environ.get("FR3_MJCF"):
        raise SystemExit("FR3_MJCF is not set: franka-sim would fetch its model from the network")
    logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(asctime)s %(name)s %(levelname)s %(message)s")

    def interrupt(_signum, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    server = FrankaSimServer(host="127.0.0.1", enable_vis=False, enable_gripper=False)
    try:
        server.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


if __name__ == "__main__":
    main()
