# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Robust tuning of the ESC-VS controller with Optuna (ROS-free).

* :mod:`.space` -- the search space, derived from the controller schema and config, or read
  from a YAML file;
* :mod:`.scenarios` -- the batch of perturbed runs a trial is scored on;
* :mod:`.objective` -- one trial: run the batch with the offline simulator and score it;
* :mod:`.study` -- the Optuna study (storage, workers, outputs).
"""
