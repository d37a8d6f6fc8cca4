"""Each benchmark owns one marked section of bench/RESULTS.md."""

import re
from pathlib import Path

RESULTS = Path(__file__).parent / 'RESULTS.md'
HEAD = '# Benchmark results\n\nWritten by the scripts in `bench/`; each owns one section.\n'


def write_section(name: str, text: str) -> Path:
    begin, end = f'<!-- {name}: begin -->', f'<!-- {name}: end -->'
    block = f'{begin}\n{text.strip()}\n{end}'
    old = RESULTS.read_text() if RESULTS.exists() else HEAD
    if begin in old:
        new = re.sub(re.escape(begin) + '.*?' + re.escape(end), lambda m: block, old,
                     flags=re.S)
    else:
        new = old.rstrip() + '\n\n' + block + '\n'
    RESULTS.write_text(new)
    return RESULTS
