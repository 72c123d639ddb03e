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


def build_parser():
    p = argparse.ArgumentParser(prog="cartilage-contact",
                                description="Biphasic cartilage contact on FEniCSx (units: mm, N, MPa, s)")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the main demo (demos/main_demo.py)")
    d.add_argument("rest", nargs=argparse.REMAINDER, help="arguments for the demo, e.g. --out DIR")
    d.set_defaults(func=cmd_demo)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    return args.func(args)
