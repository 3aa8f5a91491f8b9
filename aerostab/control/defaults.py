"""Defaults of the magnetic control hardware and of its closed loop, importable without JAX.

The paper's magnetometer and coils and the cyclogram's shortest delay; the study schema takes
its defaults from here, and :mod:`aerostab.control.magnetometer`, :mod:`aerostab.control.bdot`
and :mod:`aerostab.detumbling` build their models with them.
"""

#: Paper's magnetometer: full-scale range [T], resolution [T], noise std per axis [T].
DEFAULT_RANGE_T = 4800e-6
DEFAULT_RESOLUTION_T = 150e-9
DEFAULT_NOISE_STD_T = 1500e-9
#: 100 Hz, the AK8963 continuous measurement mode 2 [s].
DEFAULT_SAMPLE_INTERVAL_S = 0.01
#: Coil-to-sensor coupling κ [T/(A·m²)]: μ0/(4π)·2/r³ at r = 5 cm.
DEFAULT_COIL_COUPLING_T_PER_A_M2 = 1.6e-3
#: Decay time constant of the coils' field after switch-off τ_d [s] (below 1 LSB after τ_d·ln(1067) = 0.244 s).
DEFAULT_COIL_DECAY_TIME_S = 0.035

#: Minimum delay after switch-off before the magnetometer can be read [s] (the paper's cyclogram).
MIN_DELAY_S = 0.25

#: Default coil effective area S_c [m²] (the paper's flat 10-layer PCB coils).
DEFAULT_COIL_AREA_M2 = 0.5

#: Default per-axis current limit I_max [A]: S_c·I_max = 0.1 A·m² with S_c = 0.5 m².
DEFAULT_CURRENT_LIMIT_A = 0.2

#: Default longest RK4 step [s] of the compute, control and delay phases of a detumbling run
#: (:class:`aerostab.detumbling.DetumblingSteps`; chosen by the step-size study in its docstring).
DEFAULT_DETUMBLING_MAX_STEP_S = 0.05
