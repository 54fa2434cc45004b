"""Running experiments: from a validated config to plans and closed loops, in this process or in workers.

:mod:`.experiment`  plan, plant, controllers and closed loops of a config (:func:`run_experiment`)
:mod:`.plan_cache`  a folder of feedforward plans shared by processes that plan the same motion
:mod:`.workers`     worker processes that leave Ctrl-C and SIGTERM to the main process
"""
