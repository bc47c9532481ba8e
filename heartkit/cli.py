"""The ``heartkit`` console command.

Each subcommand lives next to the code it drives, in a module that defines
``configure(parser)`` (add arguments) and ``run(args) -> int``. The table below
is the pipeline, in order.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from . import __version__
from .errors import HeartkitError

#: subcommand -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "phantom": ("heartkit.phantom.cli", "generate a synthetic whole-heart cohort (images, labels, meshes)"),
    "template": ("heartkit.template.cli", "build a whole-heart template mesh from a label volume"),
    "space": ("heartkit.space.cli", "compute handles and biharmonic coordinates (the deformation space)"),
    "fit": ("heartkit.space.fit_cli", "fit the template's handles to a surface, a label map or class probabilities"),
    "train": ("heartkit.training.cli", "train the mesh-deformation network"),
    "localiser": ("heartkit.roi.cli", "train the heart localiser (the coarse pass of predict --roi auto)"),
    "predict": ("heartkit.prediction.cli", "predict whole-heart meshes for an image"),
    "evaluate": ("heartkit.metrics.cli", "compare predicted meshes with the ground truth"),
    "cfd-template": ("heartkit.cfd.template_cli", "build a simulation template (lv, lh) from the whole-heart template"),
    "cfd-mesh": ("heartkit.cfd.cli", "a 4D series to a simulation mesh with wall motion (svMultiPhysics layout)"),
    "demo": ("heartkit.demo.cli", "the whole job: data, template, space, training, prediction, report"),
    "study": ("heartkit.study.cli", "the paper's comparisons and ablations: every arm trained and tested alike"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole parser; with ``only``, the subcommand modules other than ``only``'s are not imported (their
    one-line help comes from :data:`COMMANDS`), so ``heartkit --help`` and one subcommand start fast."""
    p = argparse.ArgumentParser(prog="heartkit", description="Learned whole-heart mesh generation, on a CPU.")
    p.add_argument("--version", action="version", version=f"heartkit {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, (mod, help_) in COMMANDS.items():
        if only is not None and name != only:
            sub.add_parser(name, help=help_, add_help=False)
            continue
        m = importlib.import_module(mod)
        sp = sub.add_parser(name, help=help_, description=(m.__doc__ or help_).strip().splitlines()[0])
        m.configure(sp)
        sp.set_defaults(_run=m.run)
    return p


def _command_of(argv: list[str]) -> str:
    """The subcommand named in ``argv`` ("" when none): the first word that is not an option."""
    for a in argv:
        if not a.startswith("-"):
            return a if a in COMMANDS else ""
    return ""


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_command_of(argv))
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose + 1, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except HeartkitError as e:
        print(f"heartkit {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"heartkit {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
