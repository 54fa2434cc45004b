"""What results say: the paper's tables, scores by the double-pendulum benchmark's rules, comparisons, figures.

Reads result files (:mod:`..storage`) and runs nothing but the scorer's replay on the plant's grid.

:mod:`.report`      ``underact report``: tables of a simulation, plan or sweep file
:mod:`.scoring`     ``underact score``: a run's leaderboard criteria and scores
:mod:`.robustness`  ``underact score SWEEP``: a robustness sweep's score
:mod:`.compare`     ``underact compare``: runs side by side
:mod:`.robot_info`  ``underact robot``: a URDF's or MJCF's planar arm
:mod:`.figures`     the figures of results and sweeps (headless matplotlib)
"""
