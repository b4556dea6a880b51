"""Command line and worked-study tooling for the CartilageContact FMUs.

``cartilage-contact`` (or ``python -m cartilage_contact_cli``) builds the FMUs, runs
load cases through fmpy, draws pressure maps (eq. (8.12)), sweeps parameters with the
vectorised closed form and lists the parameter presets.  Lives outside the model
package so that ``cartilage_contact`` stays free of matplotlib and fmpy.
"""

__all__ = ["main"]


def main(argv=None) -> int:
    """Entry point of ``cartilage-contact``; returns the exit status."""
    try:
        from .cli import main as _main  # noqa: PLC0415 (keep ``import`` light)

        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C before the command's own handler is in place
        import sys  # noqa: PLC0415

        print("\ncartilage-contact: interrupted", file=sys.stderr)
        return 130
