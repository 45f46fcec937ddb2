#!/usr/bin/env python3
"""Make a keystore with sros2's own code, as `ros2 security generate_artifacts
-k KEYSTORE -p POLICY` does on a full ROS 2 install.

  sros2_keystore.py KEYSTORE POLICY      (ROS_DOMAIN_ID: the domain)

sros2 (release 0.13.0) is in ./sros2 (PROVENANCE.md); it needs `lxml` and
`cryptography` (tests/interop/requirements.txt) and rclpy (the interop venv).
Two things differ from a ROS install, neither in what is written:
- sros2 finds its XML catalogue through the ament index: a prefix with the
  `sros2` package marker is made in a temporary folder;
- sros2 checks enclave names with rclpy's `validate_namespace`, which in the
  PyPI rclpy wheel (9.1.2) fails on every name ("namespace_ argument is
  null"); the same rule (absolute, `/`-separated tokens of letters, digits
  and `_`, none starting with a digit) is checked here instead.
"""
import os
import pathlib
import re
import sys
import tempfile
import warnings

here = pathlib.Path(__file__).resolve().parent / "sros2"


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    keystore, policy = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    prefix = pathlib.Path(tempfile.mkdtemp(prefix="sros2_prefix_"))
    (prefix / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (prefix / "share/ament_index/resource_index/packages/sros2").touch()
    (prefix / "share/sros2").mkdir(parents=True)
    os.symlink(here / "xml_cache", prefix / "share/sros2/xml_cache")
    os.environ["AMENT_PREFIX_PATH"] = str(prefix)
    sys.path.insert(0, str(here))
    # sros2 0.13 uses cryptography calls that newer releases deprecate.
    warnings.simplefilter("ignore")

    import sros2.keystore._enclave as enclave
    from sros2.api._artifact_generation import generate_artifacts

    name = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$|^/$")
    enclave._is_enclave_name_valid = lambda n: bool(n) and bool(name.match(n))
    generate_artifacts(keystore, identity_names=[], policy_files=[policy])


if __name__ == "__main__":
    main()
