"""Analysis: a log becomes metrics, figures and reports.

Metrics, each defined in one module: ``contacts`` (touchdowns and lift-offs, from the one step
definition in ``fistool.sim.contacts``), ``gait`` (strides, Hildebrand terms, gait classes),
``attitude``, ``cot`` (cost of transport), ``recovery`` (disturbance recovery), ``segments``
(command segments, from the simulator's own schedules). ``summary`` declares ``summary.json``
as typed records; ``report`` computes a log's summary and writes its report folder, ``render``
turns a summary into text, Markdown, HTML and a Foxglove layout, ``figures`` and
``fis_figures`` draw. ``compare`` puts logs side by side; ``suite``, ``grid``, ``sweep`` and
``execute`` run suites of scenarios (locally or on Dask) and gate on their expectations.
"""
