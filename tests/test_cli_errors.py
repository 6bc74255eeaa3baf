"""The dispatcher: bad input is one line + exit 2; an unforeseen bug is one line + exit 1."""
import argparse

import pytest

from bcast import cli


def _parser_with(func):
    parser = cli.OneLineParser(prog="bcast")
    sub = parser.add_subparsers(dest="command", parser_class=cli.OneLineParser)
    p = sub.add_parser("boom")
    p.set_defaults(func=func)
    return parser


@pytest.mark.parametrize("argv", [
    ["no-such-command"], ["check", "--no-such-flag"], [],
    # options that mean nothing without another are refused, never ignored
    ["check", "--task", "consensus", "--runs", "5"], ["check", "--task", "consensus", "--backend", "numpy"],
    ["proofs", "--task", "consensus", "--controller", "modified"],  # Theorem 1 has one controller
    ["simulate", "--task", "consensus", "--bound", "nan"], ["simulate", "--task", "consensus", "--bound", "0"],
    ["sweep", "--task", "consensus", "--grid", "ap=0.6:1.0:2", "--bound", "-1"],
])
def test_bad_usage_is_one_line_and_exit_2(capsys, argv):
    assert cli.main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("bcast: error: ") and err.count("\n") == 1


def test_internal_error_is_one_line_and_exit_1(capsys, monkeypatch):
    def boom(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.delenv("BCAST_DEBUG", raising=False)
    monkeypatch.setattr(cli, "build_parser", lambda argv=None: _parser_with(boom))
    assert cli.main(["boom"]) == cli.EXIT_INTERNAL_ERROR
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "internal error: ZeroDivisionError" in err


def test_internal_error_traceback_with_debug(monkeypatch):
    def boom(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setenv("BCAST_DEBUG", "1")
    monkeypatch.setattr(cli, "build_parser", lambda argv=None: _parser_with(boom))
    with pytest.raises(ZeroDivisionError):
        cli.main(["boom"])
