"""Physics core: RFT three-link swimmers with a passive elastic joint (no ROS imports)."""
from .swimmer import JOINT_NAMES, SWIMMER_KINDS, LocalGeometry, Swimmer, make_swimmer

__all__ = ['JOINT_NAMES', 'SWIMMER_KINDS', 'LocalGeometry', 'Swimmer', 'make_swimmer']
from . import fourier  # noqa: E402
from .ccf import ccf, ccf_grid  # noqa: E402
from .frames import DEFAULT_FRAME, FRAMES, make_frame  # noqa: E402
from .gait import GaitEvaluation, evaluate_gait  # noqa: E402
from .passive import LimitCycleError, TransferFunction, limit_cycle, simulate_transient  # noqa: E402
from .reconstruction import net_displacement  # noqa: E402

__all__ += ['fourier', 'ccf', 'ccf_grid', 'DEFAULT_FRAME', 'FRAMES', 'make_frame', 'GaitEvaluation',
            'evaluate_gait', 'LimitCycleError', 'TransferFunction', 'limit_cycle', 'simulate_transient',
            'net_displacement']
