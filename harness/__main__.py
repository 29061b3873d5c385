"""`python -m harness` and the `sphbench` command. The CLI is imported with SIGINT blocked, so
that Ctrl-C while its libraries load (pandas takes a second, more on a cold cache; an
extension module interrupted mid-initialisation aborts the interpreter) waits until they have
loaded and is then one line and exit 1, as it is once a command runs (harness/cli.py). A Ctrl-C
in the first milliseconds, while Python itself starts (its site module), is Python's own."""

import signal
import sys


def main() -> int:
    try:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            from harness.cli import main as run_command
        finally:
            # A Ctrl-C that came during the imports is delivered here, as KeyboardInterrupt.
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    except KeyboardInterrupt:
        print("harness: error: interrupted", file=sys.stderr)
        return 1
    return run_command()


if __name__ == "__main__":
    sys.exit(main())
