"""System tests: figures tables printed in the terminal summary (whatever ``-s`` says)."""
import pytest

_TABLES = {}


@pytest.fixture
def report_row(record_property):
    """``report_row(table, header, row)``: a line of a figures table, also a junit property."""
    def add(table, header, row):
        _TABLES.setdefault(table, (header, []))[1].append(row)
        record_property(table, row)
        print(f'{table}\n{header}\n{row}')
    return add


def pytest_terminal_summary(terminalreporter):
    for title, (header, rows) in _TABLES.items():
        terminalreporter.write_sep('-', title)
        terminalreporter.write_line(header)
        for row in rows:
            terminalreporter.write_line(row)
