"""What the smooth OCP is compared against (installed as ``tsa_topp.baselines``).

- :mod:`.toppra_planner` (with :mod:`.toppra_rows`, :mod:`.toppra_constraints`) — the bang-bang
  through toppra (TOPP-RA), the TSA constraints as proved-conservative toppra path constraints;
  needs the ``toppra`` extra (``pip install 'tsa-topp[toppra]'``)
- :mod:`.ruckig_planner` — ruckig jerk-limited profiles made safe for the state-dependent limits

They import the core (:mod:`tsa_topp`) only; the core never imports them.
"""
