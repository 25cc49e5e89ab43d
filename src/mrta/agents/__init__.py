"""Decentralised allocation agents: each robot's own state plus the messages it receives.

- :mod:`mrta.agents.cbba`: the consensus-based bundle algorithm;
- :mod:`mrta.agents.auction`: sequential single-item auctions;
- :mod:`mrta.agents.hybrid`: CBBA with each robot's own colony and exchanges
  between neighbours (``cbba-aco``);
- :mod:`mrta.agents.runner`: rounds over a :class:`~mrta.comm.Network`, in
  one process or one process per agent;
- :mod:`mrta.agents.routing`: the robot's own route pricing (the one door
  into the solvers' route search and colony).
"""
