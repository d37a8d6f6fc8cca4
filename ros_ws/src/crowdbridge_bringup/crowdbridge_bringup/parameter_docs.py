"""``docs/parameters.md``: every node's parameter table, written from the code's tables.

    python -m crowdbridge_bringup.parameter_docs docs/parameters.md

A test checks that the page in the repository is what this writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from bridge_node.parameters import BRIDGE_PARAMETERS
from crowdbridge_protocol.parameters import markdown_table
from pedestrian_node.models import MODELS
from pedestrian_node.parameters import HOST_PARAMETERS


def render() -> str:
    parts = ['''# Parameters of the nodes

Written by `python -m crowdbridge_bringup.parameter_docs docs/parameters.md`
from the tables the code uses: the same table checks a scenario file before
anything starts (`crowdbridge run`) and is declared and checked by the node
itself (`--params-file`, `-p`). "set in" says whether a scenario file sets the
value (`/bridge`, `/crowd` walkers) or `crowdbridge run` writes it into the
resolved parameter file of the run (`scenario.yaml` in the run directory).
SI units throughout.

## `/bridge` (`bridge_node`)

''', markdown_table(BRIDGE_PARAMETERS), '''
## `/crowd/host_NNN` (`pedestrian_node`)

''', markdown_table(HOST_PARAMETERS)]
    for name, cls in sorted(MODELS.items()):
        parts += [f'''
## `/crowd/ped_NNNN`, model `{name}` (scenario: `/crowd` `walkers`)

A value or a distribution per walker in a scenario (see the README,
"Scenarios"); one explicit value per walker node in the resolved file.

''', markdown_table(cls.all_parameters())]
    return ''.join(parts)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = render()
    if argv:
        Path(argv[0]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
