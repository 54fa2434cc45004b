"""Config and sweep files: read, validated, and turned into the core's settings.

The layer just above the robots (:mod:`..robots`) and the peers: nothing here writes a file or runs an
experiment.

:mod:`.yaml_input`     YAML 1.2 loading, dotted ``--set`` overrides, pydantic errors as one line naming file and key
:mod:`.perturbations`  the ``perturbations`` section: the plant, its sensing, its actuators, pushes
:mod:`.controllers`    the controllers a config can select (one entry each) and their sections
:mod:`.experiment`     the experiment config (:class:`ExperimentConfig`, :func:`load_config`)
:mod:`.sweep`          sweep files: axes, points, every point validated
"""
