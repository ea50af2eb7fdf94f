"""Console tools of escvs_ros (escvs-sim, escvs-run, escvs-analyze, escvs-sweep)."""
