"""Offline tuning tools on the numerical core (ROS-free; matplotlib only in the plots module).

- :mod:`.maps`: the step-index maps of Figures 3–6 (``fracpd-maps``);
- :mod:`.loci`: equal-overshoot loci (Figures 7–8) and the tuner (``fracpd-tune``);
- :mod:`.params`: gains as the controller node's parameters and params-file;
- :mod:`.frequency`, :mod:`.baseline`: Bode data, the GL filter's static stiffness
  and the fair-PD baseline next to Table 4 (``fracpd-bode``).
"""

from fracpd_ros.tuning.errors import TuningError
from fracpd_ros.tuning.evaluation import evaluate
from fracpd_ros.tuning.frequency import LawResponse, Margins, fair_pd, law_response
from fracpd_ros.tuning.loci import Locus, TunedSet, equal_overshoot_loci, pd_overshoot_pct, tune
from fracpd_ros.tuning.maps import MapGrid, StepMap, compute_map
from fracpd_ros.tuning.params import node_parameters, params_file_text, write_params_file

__all__ = [
    "LawResponse",
    "Locus",
    "MapGrid",
    "Margins",
    "StepMap",
    "TunedSet",
    "TuningError",
    "compute_map",
    "equal_overshoot_loci",
    "evaluate",
    "fair_pd",
    "law_response",
    "node_parameters",
    "params_file_text",
    "pd_overshoot_pct",
    "tune",
    "write_params_file",
]
