"""The `cartilage-contact` command line."""

import argparse
import os
import runpy
import sys


def _demo_script():
    here = os.path.dirname(os.path.abspath(__file__))
    for base in (os.path.dirname(here), os.getcwd(), os.environ.get("CC_TOP", "")):
        path = os.path.join(base, "demos", "main_demo.py")
        if base and os.path.isfile(path):
            return path
    raise SystemExit("cartilage-contact demo: demos/main_demo.py not found; run from the checkout folder")


def cmd_demo(args):
    sys.argv = [_demo_script(), *args.rest]
    runpy.run_path(sys.argv[0], run_name="__main__")
    return 0


def cmd_run(args):
    from mpi4py import MPI

    from cartilage_contact.run import run_file

    return run_file(args.scene, args.out, MPI.COMM_WORLD)


def build_parser():
    p = argparse.ArgumentParser(prog="cartilage-contact",
                                description="Biphasic cartilage contact on FEniCSx (units: mm, N, MPa, s)")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the main demo (demos/main_demo.py)")
    d.add_argument("rest", nargs=argparse.REMAINDER, help="arguments for the demo, e.g. --out DIR")
    d.set_defaults(func=cmd_demo)
    r = sub.add_parser("run", help="run a scene file (TOML); writes summary.json, history.csv, fields")
    r.add_argument("scene", help="the scene file, e.g. demos/confined_creep.toml")
    r.add_argument("--out", required=True, help="output folder (created)")
    r.set_defaults(func=cmd_run)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    return args.func(args)
