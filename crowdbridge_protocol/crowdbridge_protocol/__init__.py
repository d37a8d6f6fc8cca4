"""The co-simulation's wire contract, shared by the bridge and the pedestrian nodes.

- :mod:`.topics` -- the topic table, node names, event names and the time
  convention (pure Python: scenario, analysis and report code use it without rclpy);
- :mod:`.qos` -- the rclpy QoS profiles of those topics and the lean-node options;
- :mod:`.codec` -- the per-step messages written and read as CDR bytes, with
  named fields (``continuous``, ``impulsive``, ``phase``);
- :mod:`.deck_motion` -- the Millennium Bridge's modal constants and the
  deck's amplitude and phase;
- :mod:`.parameters` -- parameter tables (name, unit, range, default) that drive
  the scenario check, the nodes' declarations and the documentation;
- :mod:`.spinning` -- waiting on a few subscriptions without rclpy's executor.
"""
