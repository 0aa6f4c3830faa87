"""How every JSON file the package writes and every ``--json`` listing of the CLI is written:
two-space indent, one final newline."""

from __future__ import annotations

import json
import sys


def json_text(data) -> str:
    """``data`` as JSON text, with its final newline."""
    return json.dumps(data, indent=2) + "\n"


def print_json(data) -> int:
    """Print ``data`` as JSON (a command's ``--json``); returns 0, the command's exit status."""
    sys.stdout.write(json_text(data))
    return 0
