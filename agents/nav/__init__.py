"""Navigation agents: a planner around the tracking agents, a DWA baseline (and PPO).

* :class:`~agents.nav.planner_agent.PlannerTrackerAgent`: plans on the known map
  (:mod:`annav_gym.planning`) and lets any tracking agent follow the plan, replanning when
  the robot deviates or the range sensor sees the path blocked.
* :class:`~agents.nav.dwa.DWAAgent`: the Dynamic Window Approach on the range sensor and the
  goal only.
"""
