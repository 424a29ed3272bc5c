"""What every verb shares: a throwaway node of its own, clean stdout, one-line errors, and the
command's main (one subcommand per verb module, as ros2cli's verb extensions)."""
from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import signal
import sys


class CliError(Exception):
    """A one-line error; status: the tool's exit status (1, or 2 for an input refused at a limit)."""

    def __init__(self, message: str, status: int = 1):
        super().__init__(message)
        self.status = status


@contextlib.contextmanager
def dds_noise_to_stderr():
    """While the tool runs, what the DDS library prints on file descriptor 1 (e.g. Fast DDS's
    `RTPS_TRANSPORT_SHM Error ... open_and_lock_file failed` when processes start together) goes
    to stderr, so that stdout holds only the tool's output (a dump redirected to a file stays a
    valid parameter file). Python's sys.stdout keeps writing to the real stdout. Nothing is done
    when sys.stdout is not file descriptor 1 (e.g. captured by a test)."""
    try:
        sys.stdout.flush()
        redirect = sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError):
        redirect = False
    if not redirect:
        yield
        return
    saved = os.dup(1)
    original = sys.stdout
    stream = io.TextIOWrapper(io.FileIO(saved, "w", closefd=False), encoding=original.encoding,
                              errors=original.errors, line_buffering=True)
    os.dup2(2, 1)
    sys.stdout = stream
    try:
        yield
    finally:
        with contextlib.suppress(Exception):
            stream.flush()
        sys.stdout = original
        os.dup2(saved, 1)
        os.close(saved)


@contextlib.contextmanager
def tool_node(prefix: str):
    """(node, executor) in a context of their own, without parameter services or rosout; all
    shut down on the way out (the executor first: its __del__ after the context's shutdown prints
    a traceback). Ctrl-C is Python's KeyboardInterrupt alone (run_tool), as in kb_run: rclpy's
    own handler would also shut the context down from its signal thread while this thread's
    cleanup destroys the node."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = rclpy.create_node(f"_{prefix}_{os.getpid()}", context=context, start_parameter_services=False,
                                 enable_rosout=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        yield node, executor
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def command_main(prog: str, doc: str, verbs: dict, argv=None) -> int:
    """main() of a command (kb_topic, kb_param, ...), doc its module's docstring: verbs maps each verb's name to its module,
    which has HELP, add_arguments(parser) and run(args) -> exit status. argv is parsed, a
    --timeout <= 0 or a check(args) message refused (exit 2), then run(args) goes through run_tool."""
    parser = argparse.ArgumentParser(prog=prog, description=doc.split("\n\n")[0], epilog=doc.split("\n\n", 1)[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    for name, module in verbs.items():
        module.add_arguments(sub.add_parser(name, help=module.HELP, description=module.HELP))
    args = parser.parse_args(argv)
    args.prog = prog
    verb = verbs[args.verb]
    if timeout_refused(prog, getattr(args, "timeout", 1.0)):
        return 2
    problem = getattr(verb, "check", lambda _: None)(args)
    if problem:
        print(f"{prog}: error: {problem}", file=sys.stderr)
        return 2
    return run_tool(prog, lambda: verb.run(args))


def add_timeout(parser, what: str, default: float = 5.0):
    parser.add_argument("--timeout", type=float, default=default, metavar="SECONDS",
                        help=f"how long to wait for {what} (default {default:g})")


def timeout_refused(prog: str, timeout: float) -> bool:
    """Say so and return True unless --timeout is a positive finite number of seconds."""
    if 0 < timeout < math.inf:
        return False
    print(f"{prog}: error: --timeout must be a positive number of seconds", file=sys.stderr)
    return True


def run_tool(prog: str, body) -> int:
    """body() -> exit status, with DDS noise off stdout; Ctrl-C and a closed pipe exit 0, errors
    print one line (never a traceback) and exit 1 (a CliError: its status). Ctrl-C works even when the tool was started
    with SIGINT ignored (a background job of a non-interactive shell: Python then leaves it
    ignored, and `kb_topic hz` ran on after SIGINT in CI)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with dds_noise_to_stderr():
            return body()
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # kb_topic echo ... | head
        sys.stderr.close()
        return 0
    except CliError as err:
        print(f"{prog}: error: {err}", file=sys.stderr)
        return err.status
    except Exception as err:  # noqa: BLE001 - one line, never a traceback
        from rclpy.executors import ExternalShutdownException
        if isinstance(err, ExternalShutdownException):
            return 0
        print(f"{prog}: error: {type(err).__name__}: {' '.join(str(err).split())}", file=sys.stderr)
        return 1
