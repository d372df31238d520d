"""The command-line entry points' shared one-line error exit (pomrl.cli.fail)."""

import io

import pytest

from pomrl.cli import fail


def test_fail_folds_a_multiline_message_onto_one_line_and_exits_2(capsys):
    err = ValueError("metrics.csv: its columns differ\n  expected: a, b\n  found:    a")
    with pytest.raises(SystemExit) as exc:
        fail(err, "pomrl.train")
    assert exc.value.code == 2
    assert capsys.readouterr().err == "pomrl.train: error: metrics.csv: its columns differ expected: a, b found: a\n"


def test_fail_writes_to_the_stream_it_is_given_without_a_prog():
    stream = io.StringIO()
    with pytest.raises(SystemExit):
        fail("bad  value", file=stream)
    assert stream.getvalue() == "error: bad value\n"
