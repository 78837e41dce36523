"""`ros2` for a ROS 2 install without ros2cli (the PyPI wheels).

ros2cli is not published on PyPI, so a pip-installed Jazzy has no `ros2`
command. This shim provides `ros2 run`, with the same lookup as ros2run: the
package prefix from the ament index, then the executable in
<prefix>/lib/<package>/; and the verbs a user types first, on rclpy, from the
workspace (sanm_bringup.verbs.ros2_verbs): `ros2 topic list|echo|hz|info`,
`ros2 node list`, `ros2 bag info|play`. Wherever a real ros2cli is installed
the shim hands over to it (and scripts/install_ros2_verb.py does not install
the shim at all), so it never shadows the real command.
"""
import os
import shutil
import sys

USAGE = "usage: ros2 run [--prefix PREFIX] <package_name> <executable_name> [argv ...]"
#: the verbs of sanm_bringup.verbs.ros2_verbs (the workspace must be sourced: scripts/env.sh)
VERBS = ("topic", "node", "bag")
HELP = f"""usage: ros2 <verb> ...   (sanm-transport shim; ros2cli is not installed here)

verbs:
  run     {USAGE[len("usage: ros2 run "):]}
  topic   list [-t] | echo <topic> [type] [--once] [--csv] | hz <topic> | info <topic> [-v]
  node    list
  bag     info <bag> | play <bag> [-r RATE] [--topics T ...] [-d DELAY]

`ros2 <verb> --help` for each; no launch, no daemon: see docs/usage.md ("Watch it live")."""


def _real_ros2():
    """A real ros2cli `ros2` on PATH other than this file, or None."""
    me = os.path.realpath(__file__)
    for d in os.environ.get("PATH", "").split(os.pathsep):
        cand = os.path.join(d, "ros2")
        if os.path.isfile(cand) and os.access(cand, os.X_OK) and os.path.realpath(cand) != me:
            try:
                with open(cand, "rb") as fh:
                    if b"ros2_run_shim" in fh.read(4096):
                        continue
            except OSError:
                continue
            return cand
    return None


def _fail(msg, code=1):
    print(msg, file=sys.stderr)
    sys.exit(code)


def main(argv):
    try:
        import ros2cli  # noqa: F401  (a real ros2cli importable here: use it)
        from ros2cli.cli import main as ros2cli_main
        sys.exit(ros2cli_main())
    except ImportError:
        pass
    real = _real_ros2()
    if real:
        os.execv(real, [real] + argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(HELP)
        return 0
    if argv[0] in VERBS:
        try:
            from sanm_bringup.verbs.ros2_verbs import main as verbs_main
        except ImportError:
            _fail(f"ros2 {argv[0]}: the workspace is not on this shell (source scripts/env.sh)", 2)
        return verbs_main(argv)
    if argv[0] != "run":
        _fail(f"ros2: verb '{argv[0]}' needs ros2cli, which is not installed here; this environment "
              f"provides 'ros2 run' and 'ros2 {'|'.join(VERBS)}' (ros2 --help)", 2)
    args = argv[1:]
    prefix = []
    if args[:1] == ["--prefix"]:
        if len(args) < 2:
            _fail(USAGE, 2)
        prefix = args[1].split()
        args = args[2:]
    if args[:1] in (["-h"], ["--help"]):
        print(USAGE)
        return 0
    if len(args) < 2:
        _fail(USAGE, 2)
    package, executable, rest = args[0], args[1], args[2:]
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        pkg_prefix = get_package_prefix(package)
    except PackageNotFoundError:
        _fail(f"Package '{package}' not found")
    exe = os.path.join(pkg_prefix, "lib", package, executable)
    if not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
        libdir = os.path.join(pkg_prefix, "lib", package)
        found = sorted(os.listdir(libdir)) if os.path.isdir(libdir) else []
        hint = f" (executables of '{package}': {', '.join(found)})" if found else ""
        _fail(f"No executable found: '{executable}' in package '{package}'{hint}")
    cmd = prefix + [exe] + rest
    if prefix:
        path = shutil.which(prefix[0])
        if not path:
            _fail(f"ros2 run: prefix command '{prefix[0]}' not found")
        os.execv(path, cmd)
    os.execv(exe, cmd)


def _quiet_on_closed_pipe(run):
    """`ros2 --help | head`: the reader went away; no traceback, exit 141 (as SIGPIPE)."""
    try:
        code = run()
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return 141


if __name__ == "__main__":
    sys.exit(_quiet_on_closed_pipe(lambda: main(sys.argv[1:])))
