"""SROS2 asked of the pip wheels (issue 15): one ``error:`` line and exit 2, no traceback.

The wheels' Fast DDS is built without its security libraries, so security cannot be enabled
in pip mode (docs/threat_model.md); what a user who tries gets must say so."""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

_NODE = """
import sys
from rclpy.node import Node
from pe_ros.nodes.common import run_node
sys.exit(run_node(lambda: Node("probe"), []))
"""


def _enclave(keystore, name: str) -> None:  # type: ignore[no-untyped-def]
    """The files rcl looks for in an enclave (dummies: this Fast DDS never reads them)."""
    d = keystore / "enclaves" / name
    d.mkdir(parents=True)
    for f in ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem",
              "governance.p7s", "permissions.p7s"):
        (d / f).write_text("not a certificate\n")


#: keystore case -> the start of the expected error line
CASES = {
    "missing": "ROS security (ROS_SECURITY_*): failed to initialize rcl: SECURITY ERROR: "
               "directory",
    "enclave": "ROS security is enabled (ROS_SECURITY_ENABLE=true) but this Fast DDS has no "
               "security libraries",
}


@pytest.mark.slow      # ~6 s: two fresh interpreters (started together) importing rclpy
def test_security_enabled_in_pip_mode_is_one_line(tmp_path) -> None:
    """Bug caught: ``Enforce`` with a missing keystore ended in an RCLError traceback at
    rclpy.init, and a keystore with the node's enclave in an RCLError traceback at the
    node's creation (rmw: "This Fast DDS version doesn't have the security libraries"). Both
    must be a single ``error:`` line naming the cause, exit status 2."""
    procs = {}
    for case in CASES:
        ks = tmp_path / case
        if case == "enclave":
            _enclave(ks, "pe_ros")
        env = dict(os.environ, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
                   ROS_SECURITY_KEYSTORE=str(ks), ROS_SECURITY_ENCLAVE_OVERRIDE="/pe_ros")
        # common.run_node is every node's main(); a bare node keeps the start short
        procs[case] = subprocess.Popen([sys.executable, "-c", _NODE], env=env, text=True,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    for case, proc in procs.items():
        _, err = proc.communicate(timeout=120)
        errors = [ln for ln in err.splitlines() if ln.startswith("error:")]
        assert proc.returncode == 2, (case, err)
        assert "Traceback" not in err, (case, err)
        assert len(errors) == 1 and errors[0].startswith(f"error: {CASES[case]}"), (case, err)
