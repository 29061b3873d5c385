"""`python -m harness` and the `sphbench` command. The CLI is imported inside the guard, so that
Ctrl-C while its libraries load (pandas and matplotlib take seconds on a cold cache) is one line
and exit 1, as it is once a command runs (harness/cli.py)."""

import sys


def main() -> int:
    try:
        from harness.cli import main as run_command
    except KeyboardInterrupt:
        print("harness: error: interrupted", file=sys.stderr)
        return 1
    return run_command()


if __name__ == "__main__":
    sys.exit(main())
