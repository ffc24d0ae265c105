"""Progress output goes to the process's stderr at the time it is written: a default bound
at import kept the stream of whichever test first imported the module (a capture closed
after that test), and a later sweep failed with 'I/O operation on closed file' when
tests/cli/test_cli.py ran before tests/cli/test_outputs_and_options.py."""

import io
import sys
import time


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_sweep_progress_writes_to_the_current_stderr(monkeypatch):
    from tsmdob.sweep import runner

    fake = _Tty()
    monkeypatch.setattr(sys, "stderr", fake)
    runner._progress(1, 2, time.perf_counter())
    assert "1/2 chunks" in fake.getvalue()


def test_design_progress_defaults_to_the_stderr_of_the_moment():
    import inspect

    from tsmdob.design import design

    # not a stream object bound at import, which could be closed by the time it is written
    assert inspect.signature(design).parameters["progress"].default == "stderr"
