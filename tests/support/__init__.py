"""What the tests share, and nothing else: the problems every test builds its moves from
(:mod:`.problems`), the planner contract for every device (:mod:`.contract`), its long soak
(:mod:`.soak`, ``python -m tests.soak``) and a loopback Dask cluster (:mod:`.loopback`)."""
