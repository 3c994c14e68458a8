"""`make bench`: every benchmark of the project, printing figures and ratios."""
import runpy
from pathlib import Path

HERE = Path(__file__).parent
for name in ("plant_bench.py", "estimator_bench.py", "lockstep_bench.py", "startup_bench.py", "realtime_bench.py", "fleet_bench.py",
             "gcs_bench.py", "gains_bench.py", "controllers_bench.py", "campaign_bench.py", "flood_bench.py", "power_cut_bench.py"):
    runpy.run_path(str(HERE / name), run_name="__main__")
