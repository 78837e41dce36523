"""Install the `ros2 run` shim into a venv's bin/ unless a real ros2cli exists.

Usage: python scripts/install_ros2_verb.py <venv>
Idempotent; removes a stale shim when ros2cli becomes importable.
"""
import importlib.util
import sys
from pathlib import Path

venv = Path(sys.argv[1])
target = venv / "bin" / "ros2"
shim = Path(__file__).with_name("ros2_run_shim.py").read_text()
content = f"#!{venv / 'bin' / 'python'}\n# ros2_run_shim (installed by scripts/install_ros2_verb.py)\n{shim}"
if importlib.util.find_spec("ros2cli") is not None:
    if target.exists() and b"ros2_run_shim" in target.read_bytes()[:4096]:
        target.unlink()
    sys.exit(0)
if target.exists() and b"ros2_run_shim" not in target.read_bytes()[:4096]:
    sys.exit(0)  # someone else's ros2: never overwrite
if not target.exists() or target.read_text() != content:
    target.write_text(content)
    target.chmod(0o755)
