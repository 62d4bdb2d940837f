"""``cuetrack-plugins``: the installed plugins, their components and where each came from.

Plugins that failed (to import, or in their register hook) are listed as ``FAILED`` with the
reason; plugins disabled by ``CUETRACK_DISABLE_PLUGINS`` as ``disabled``. ``kind=KIND`` (or
``--kind KIND``) lists the components of one kind.

Examples::

    cuetrack-plugins
    cuetrack-plugins kind=cue
"""

from __future__ import annotations

import argparse
import sys

from cuetrack.cli.common import cli_entry
from cuetrack.errors import CuetrackError


@cli_entry
def main(argv: list[str] | None = None) -> None:
    from cuetrack.cli.help import clean_doc, key_values_as_flags, version_line

    parser = argparse.ArgumentParser(
        prog="cuetrack-plugins",
        description=clean_doc(__doc__ or ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--kind", help="only components of this kind (cue, tracker, ...)")
    parser.add_argument("--version", action="version", version=version_line("cuetrack-plugins"))
    from cuetrack.plugin_host.host import DISABLE_ENV, default_host

    try:
        args = parser.parse_args(
            key_values_as_flags(sys.argv[1:] if argv is None else argv, parser)
        )
        host = default_host()
    except CuetrackError as exc:
        print(f"cuetrack: {exc}", file=sys.stderr)
        sys.exit(2)
    print("plugins (entry-point group 'cuetrack'):")
    for info in host.plugins:
        print(f"  {info.name:<22} {info.distribution or '-':<20} {info.module}")
    for failure in host.failed:
        print(f"  {failure.name:<22} {'FAILED':<20} {failure.line()}")
    for name in host.disabled:
        print(f"  {name:<22} {'disabled':<20} ({DISABLE_ENV} or plugins.disable)")
    print()
    specs = host.registry.specs(args.kind)
    if args.kind and not specs:
        known = ", ".join(sorted({s.kind for s in host.registry.specs()}))
        print(f"cuetrack: no components of kind '{args.kind}'; kinds: {known}", file=sys.stderr)
        sys.exit(2)
    print(f"{'kind':<20} {'name':<22} {'provider':<34} summary")
    for spec in specs:
        provider = f"{spec.provider} ({spec.distribution})" if spec.distribution else spec.provider
        print(f"{spec.kind:<20} {spec.name:<22} {provider:<34} {spec.summary}")


if __name__ == "__main__":  # pragma: no cover
    main()
