"""A pedestrian host node's own parameters (its walkers have their model's table)."""

from __future__ import annotations

from crowdbridge_protocol.parameters import ParameterSpec as P
from crowdbridge_protocol.parameters import table

HOST_PARAMETERS = table(
    P('walkers', '', None, kind='strings', scenario=False,
      description="node names of this host's walkers (inside /crowd)"),
    P('model', '', 'oscillator', kind=str, description='walker model (/crowd model)'),
    P('coupling_step', 's', 0.01, 1e-6, True, 'coupling step h (from /**)', scenario=False),
    P('deck_natural_frequency', 'rad/s', None, 0.0, False,
      "the deck's natural angular frequency", scenario=False),
    P('deck_sway_frequency', 'rad/s', 0.0, 0.0, True,
      'the frequency the deck sways at if not its natural one (a treadmill motion; '
      '0: the natural frequency): biped walkers on fixed-ground gaits design their '
      'feed-forward for it', scenario=False),
    P('expected_force_subscribers', '1', 1, 0.0, True,
      'readers of /crowd/foot_forces to wait for before the first reply (bridge, recorder)',
      kind=int, scenario=False),
    P('discovery_timeout', 's', 120.0, 0.0, False,
      'wall-clock time to wait for them', scenario=False),
    P('scene_rate', 'Hz', 20.0, 0.0, True,
      'simulated rate of its walkers on /crowd/scene (0: off; from /bridge scene_rate)',
      scenario=False),
)
