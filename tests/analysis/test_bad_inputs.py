"""Bad input everywhere a user can reach it: one table, one expectation.

A library call raises the project's typed error (:mod:`tsa_topp.errors`) with a message naming the
quantity, its value and its bound; the CLI prints exactly one line on stderr and exits with 2 (3
where the input is well formed but the move cannot be planned: analysis/cli/exit_codes.py). Never a
raw exception, never ``None``. Each row below is a test case (its id is the first column;
``test_the_table_lists_every_case`` keeps this table and the cases in step). Faults that are not
bad input — a damaged cache, a closed pipe, strokes and limits at the edge of what the planners
represent — are the table of tests/analysis/test_faults.py.

Library
=======
=====================================  ================================  ==========================
id                                     input                             expected
=====================================  ================================  ==========================
params-nan-mass                        TSAParams(mass=nan)               Invalid: "not finite"
params-negative-mass                   TSAParams(mass=-1)                Invalid: "must be > 0"
params-negative-friction               TSAParams(payload_viscous=-0.1)   Invalid: "must be >= 0"
params-string-length                   TSAParams(length="169")           Invalid: "must be a number"
params-none-radius                     TSAParams(radius=None)            Invalid: "must be a number"
params-bool-mass                       TSAParams(mass=True)              Invalid: "must be a number"
params-inf-stiffness                   TSAParams(k_axial=inf)            Invalid: "not finite"
params-radius-above-length             TSAParams(radius=0.2)             Invalid: "below the string length"
limits-zero-tension                    Limits(min_tension=0)             Invalid: "must be > 0"
limits-inf-torque                      Limits(max_torque=inf)            Invalid: "not finite"
limits-nan-speed                       Limits(max_speed=nan)             Invalid: "not finite"
limits-string-torque                   Limits(max_torque="35e-3")        Invalid: "must be a number"
transition-nan-start                   Transition(nan, 30 mm)            Invalid: "finite number"
transition-string-goal                 Transition(5 mm, "30")            Invalid: "finite number"
transition-at-zero                     Transition(0, 30 mm)              Invalid: "operating range"
transition-beyond-0.3L                 Transition(5 mm, 60 mm)           Invalid: "operating range"
transition-no-move                     Transition(5 mm, 5 mm)            Invalid: "nothing to plan"
transition-params-type                 Transition(.., params="x")        Invalid: "must be a TSAParams"
transition-limits-none                 Transition(.., limits=None)       Invalid: "must be a Limits"
transition-cannot-hold                 45 mm under 20 mN·m               Infeasible: "holding torque"
transition-tension-above-rest          T_min = 30 N                      Infeasible: "below min_tension"
trajectory-transition-type             Trajectory("x", ..)               Invalid: "must be a Transition"
trajectory-nan-coeffs                  Trajectory(.., [[nan]])           Invalid: "must be finite"
trajectory-breaks-not-increasing       breaks [0, 0]                     Invalid: "increase strictly"
trajectory-shapes                      3 breaks, 1 piece                 Invalid: "breaks of shape"
evaluate-nan                           traj.evaluate(nan)                Invalid: "finite"
evaluate-string                        traj.evaluate("x")                Invalid: "numbers"
sample-zero-rate                       traj.sample(0)                    Invalid: "sample rate"
csv-negative-rate                      traj.to_csv(f, rate_hz=-1)        Invalid: "sample rate"
dense-zero                             traj.dense(0)                     Invalid: "min_samples"
verify-type                            verify("x")                       Invalid: "must be a Trajectory"
verify-transition-type                 verify(traj, transition="x")      Invalid: "must be a Transition"
verify-negative-tol                    verify(traj, tol=-1)              Invalid: "tol"
registry-unknown-planner               registry.plan(tr, "nope")         Invalid: lists the names
planner-not-a-transition[<name>]       every planner, "x"                Invalid: "must be a Transition"
planner-unknown-option[<name>]         every planner, bogus=1            Invalid: "do not apply"
phase-plane-gridpoints-3               gridpoints=3                      Invalid: ">= 10"
phase-plane-gridpoints-float           gridpoints=100.0                  Invalid: "integer"
toppra-gridpoints-bool                 gridpoints=True                   Invalid: "integer"
toppra-unknown-solver                  solver="nope"                     Invalid: lists the solvers
toppra-solver-int                      solver=3                          Invalid: "unknown toppra solver"
toppra-unknown-parametrizer            parametrizer="nope"               Invalid: lists them
toppra-zero-iterations                 plan_toppra(max_iterations=0)     Invalid: "max_iterations"
ruckig-zero-jerk                       max_jerk=0                        Invalid: "max_jerk"
ruckig-nan-jerk                        max_jerk=nan                      Invalid: "max_jerk"
ruckig-string-jerk                     max_jerk="500"                    Invalid: "max_jerk"
ruckig-vanishing-jerk                  max_jerk=1e-9                     Invalid: "outside [1e-06, 1e+09]"
ruckig-huge-jerk                       max_jerk=1e10                     Invalid: "outside"
ruckig-rtol                            plan_ruckig(rtol=0.5)             Invalid: "rtol"
ruckig-expand-string                   plan_ruckig(expand="no")          Invalid: "True or False"
ocp-intervals-5                        intervals=5                       Invalid: ">= 10"
ocp-intervals-float                    intervals=10.0                    Invalid: "integer"
ocp-negative-weight                    smoothing_weight=-1               Invalid: "smoothing_weight"
ocp-nan-weight                         smoothing_weight=nan              Invalid: "smoothing_weight"
ocp-string-weight                      smoothing_weight="1e-7"           Invalid: "smoothing_weight"
ocp-zero-budget                        time_budget=0                     Invalid: "(0, 10]"
ocp-huge-budget                        time_budget=11                    Invalid: "(0, 10]"
ocp-string-budget                      time_budget="5%"                  Invalid: "must be a number"
ocp-budget-and-weight                  time_budget=0.05, w_x=4e-7        Invalid: "either"
ocp-budget-too-tight                   time_budget=0.005 (N = 100)       Infeasible: "too tight"
ocp-unknown-solver                     solver="snopt"                    Invalid: lists the solvers
ocp-zero-max-iter                      max_iter=0                        Invalid: "max_iter"
ocp-float-max-iter                     max_iter=2.5                      Invalid: "max_iter"
ocp-warm-start-type                    warm_start="x"                    Invalid: "warm_start"
ocp-jerk-negative-jerk                 max_jerk=-1                       Invalid: "max_jerk"
ocp-planner-params-type                OCPPlanner("x", Limits())         Invalid: "must be a TSAParams"
ocp-planner-other-limits               solve() under other limits        Invalid: "differ"
online-zero-budget                     online, time_budget=0             Invalid: "(0, 10]"
online-unknown-check                   online, check="fast"              Invalid: "unknown"
online-atlas-type                      online, atlas=(7, 25)             Invalid: "must be an AtlasSpec"
online-dilation-below-one              online, max_dilation=0.9          Invalid: ">= 1"
online-dilation-huge                   online, max_dilation=3            Invalid: "[1, 2]"
online-atlas-one-position              AtlasSpec(positions=1)            Invalid: ">= 2"
online-atlas-zero-twist                AtlasSpec(min_twist=0)            Invalid: "min_twist"
plant-negative-damping                 PlantConfig(damping_ratio=-1)     Invalid: ">= 0"
plant-string-damping                   PlantConfig(damping_ratio="x")    Invalid: ">= 0"
plant-zero-saturation                  PlantConfig(max_torque=0)         Invalid: "> 0"
plant-params-type                      PlantConfig(params="x")           Invalid: "must be a TSAParams"
plant-negative-coulomb-scale           PlantConfig(coulomb_scale=-1)     Invalid: ">= 0"
plant-unknown-reaction                 PlantConfig(reaction="x")         Invalid: lists the reactions
sensors-negative-counts                Sensors(counts_per_rev=-1)        Invalid: ">= 0"
sensors-estimator-type                 Sensors(estimator="kalman")       Invalid: "must be a"
estimator-unknown                      VelocityEstimator("x")            Invalid: lists the kinds
estimator-lowpass-without-cutoff       VelocityEstimator("lowpass1")     Invalid: "cutoff_hz"
estimator-nan-cutoff                   ("lowpass1", cutoff_hz=nan)       Invalid: "cutoff_hz = nan"
estimator-zero-samples                 ("average", samples=0)            Invalid: "samples"
kalman-zero-noise                      KalmanEstimator(disturbance_noise=0)  Invalid: "> 0"
kalman-string-noise                    KalmanEstimator(disturbance_noise="x")  Invalid: "> 0"
kalman-negative-measurement-noise      KalmanEstimator(X_noise=-1e-6)    Invalid: "> 0"
kalman-nan-damping                     KalmanEstimator(damping_ratio=nan)  Invalid: ">= 0"
kalman-disturbances-type               KalmanEstimator(disturbances=1)   Invalid: "True or False"
rig-unknown-units                      Rig(units="x")                    Invalid: lists the readings
rig-estimator-type                     Rig(estimator="kalman")           Invalid: "must be a"
rig-negative-stiffness                 Rig(stiffness_scale=-1)           Invalid: "> 0"
rig-stiction-below-one                 Rig(stiction_ratio=0.5)           Invalid: ">= 1"
calibration-unknown-estimator          estimator_named("x")              Invalid: lists the names
calibration-grid-keys                  sweep(grid={"units": ...})        Invalid: "do not match"
gains-unknown-units                    ReferenceGains(units="x")         Invalid: lists the readings
pair-params-negative-pulley            PairParams(pulley_radius=-0.01)   Invalid: "must be > 0"
pair-params-nan-gravity                PairParams(gravity_torque=nan)    Invalid: "not finite"
pair-params-rest-beyond-0.3L           PairParams(rest_contraction=0.06) Invalid: "operating range"
pair-params-angle-order                min_angle=1 > max_angle=0         Invalid: "below max_angle"
pair-params-tsa-type                   PairParams(tsa_1="x")             Invalid: "must be a TSAParams"
pair-limits-side-type                  PairLimits(side_1="x")            Invalid: "must be a Limits"
pair-limits-max-below-min              PairLimits(max_tension_1=3)       Invalid: "above min_tension"
pair-limits-max-nan                    PairLimits(max_tension_2=nan)     Invalid: "must be a number"
pair-transition-nan-start              PairTransition(nan, 0.5)          Invalid: "finite number"
pair-transition-out-of-range           PairTransition(0, 1.2 rad)        Invalid: "joint range ends"
pair-transition-released               goal where string 2 < 0.1 mm      Invalid: "released below"
pair-transition-no-move                PairTransition(0.3, 0.3)          Invalid: "nothing to plan"
pair-transition-params-type            PairTransition(.., params="x")    Invalid: "must be a PairParams"
pair-transition-cannot-hold            G₀ = 0.52 N·m at 0.8 rad          Infeasible: "holding torque_1"
pair-transition-cannot-hold-tmax       T_max = 20 N at 0.8 rad           Infeasible: "holding tension_1"
params-negative-load-spring            TSAParams(load_stiffness=-1)      Invalid: "must be >= 0"
params-no-load                         TSAParams(gravity=0)              Invalid: "nothing loads the string"
spring-negative-rate                   SpringReturnParams(k_s=-0.1)      Invalid: "spring_rate"
spring-zero-pulley                     SpringReturnParams(rho=0)         Invalid: "pulley_radius"
spring-too-weak                        k_s = 0.02 N·m/rad, 0° -> 90°     Infeasible: "holds only"
spring-outside-range                   0° -> 200°                        Invalid: "outside the joint's range"
spring-no-move                         28.6° -> 28.6°                     Invalid: "nothing to plan"
spring-cannot-hold                     0° -> 90° under 10 mN·m           Infeasible: "holding torque"
pair-trajectory-transition-type        PairTrajectory("x", ..)           Invalid: "PairTransition"
pair-trajectory-tension-shape          tension_coeffs of 2 pieces        Invalid: "tension_coeffs"
pair-verify-type                       verify_pair("x")                  Invalid: "PairTrajectory"
pair-registry-unknown-planner          registry.plan_pair(tr, "nope")    Invalid: lists the names
pair-planner-not-a-transition[<name>]  every pair planner, "x"           Invalid: "PairTransition"
pair-planner-unknown-option[<name>]    every pair planner, bogus=1       Invalid: "do not apply"
pair-phase-plane-policy                policy="x"                        Invalid: lists the policies
pair-ocp-negative-tension-rate         tension_rate_weight=-1            Invalid: "tension_rate_weight"
pair-ocp-solver                        solver="fatrop"                   Invalid: lists the solvers
pair-ocp-warm-start-type               warm_start="x"                    Invalid: "warm_start"
pair-ocp-planner-other-limits          solve() under other limits        Invalid: "differ"
pair-toppra-gridpoints                 gridpoints=3                      Invalid: ">= 10"
pair-plant-params-type                 PairPlantConfig(params="x")       Invalid: "must be a PairParams"
pair-plant-damping-negative            PairPlantConfig(damping_ratio=-1) Invalid: "damping_ratio"
pair-sensors-velocity-filter           PairSensors(VelocityEstimator())  Invalid: "KalmanEstimator"
pair-sensors-joint-step-negative       PairSensors(joint_step=-1e-3)     Invalid: "joint_step"
pair-track-hold-negative               track_pair(.., hold=-1)           Invalid: "hold = -1"
pair-track-sequence-gap                two moves that do not chain       Invalid: "starts at"
=====================================  ================================  ==========================

TOML parameter files (load_toml; the same reader behind every --params)
=======================================================================
=====================================  ================================  ==========================
toml-missing-key                       no mass_kg                        Invalid: "missing key"
toml-string-for-number                 mass_kg = "2 kg"                  Invalid: "must be a number"
toml-negative                          mass_kg = -2.05                   Invalid: "must be > 0"
toml-nan                               mass_kg = nan                     Invalid: "not finite"
toml-inf                               k_axial_N = inf                   Invalid: "not finite"
toml-bool                              mass_kg = true                    Invalid: "must be a number"
toml-unknown-key                       mass_g                            Invalid: "unknown key"
toml-unknown-table                     [extra]                           Invalid: "unknown table"
toml-limits-missing-key                [limits] without min_tension_N    Invalid: "missing key"
toml-limits-negative                   max_torque_Nm = -0.035            Invalid: "must be > 0"
toml-syntax                            "[tsa"                            Invalid: "not valid TOML"
toml-missing-file                      no such file                      Invalid: "cannot read"
pair-toml-single-device-file           a [tsa]-only file                 Invalid: "missing table [pair]"
pair-toml-mixed-tables                 [tsa] and [tsa_1]                 Invalid: "cannot be mixed"
pair-toml-one-side                     [tsa_1] without [tsa_2]           Invalid: "missing table [tsa_2]"
pair-toml-payload-key                  mass_kg in [tsa]                  Invalid: "unknown key"
pair-toml-missing-key                  no gravity_torque_Nm              Invalid: "missing key"
pair-toml-negative-pulley              pulley_radius_m = -0.0125         Invalid: "must be > 0"
pair-toml-max-tension-string           max_tension_N = "60"              Invalid: "must be a number"
pair-toml-unknown-table                [joint]                           Invalid: "unknown table"
=====================================  ================================  ==========================

Command line (each: exit 2, one line on stderr, nothing on stdout; "exit 3": the move is infeasible or refused)
================================================================================================
=====================================  ================================  ==========================
cli-from-not-a-number                  plan --from x                     "invalid float value"
cli-from-missing                       plan --to 30                      "required: --from"
cli-from-nan                           plan --from nan                   "--from = nan mm"
cli-to-beyond                          plan --to 60                      "--to = 60 mm … range"
cli-same-ends                          plan --from 5 --to 5              "nothing to plan"
cli-torque-negative                    --torque -5                       "--torque = -5 mN·m"
cli-torque-nan                         --torque nan                      "--torque = nan mN·m"
cli-torque-cannot-hold                 --torque 10                       "holding torque at the goal"  (exit 3)
cli-speed-zero                         --speed 0                         "--speed = 0 rad/s"
cli-speed-inf                          --speed inf                       "--speed = inf rad/s"
cli-tension-negative                   --tension-min -1                  "--tension-min = -1 N"
cli-tension-above-rest                 --tension-min 25 (down)           "below min_tension = 25 N"  (exit 3)
cli-method-unknown                     --method nope                     "invalid choice"
cli-gridpoints-small                   --gridpoints 3                    "--gridpoints = 3"
cli-gridpoints-float                   --gridpoints 2.5                  "invalid int value"
cli-option-not-for-method              --intervals 50 (phase-plane)      "do not apply"
cli-intervals-small                    --method ocp --intervals 5        "--intervals = 5"
cli-smoothing-negative                 --smoothing -1                    "--smoothing = -1.0"
cli-budget-zero                        --time-budget 0                   "--time-budget = 0 %"
cli-budget-not-a-number                --time-budget x                   "invalid percentage"
cli-budget-and-smoothing               --time-budget 5 --smoothing 1e-7  "either --time-budget"
cli-budget-for-phase-plane             --time-budget 5 (phase-plane)     "do not apply"
cli-jerk-zero                          --method ruckig --jerk 0          "--jerk = 0.0 m/s³"
cli-jerk-vanishing                     --method ruckig --jerk 1e-9       "outside"
cli-solver-unknown                     --method ocp --solver snopt       "snopt"
cli-parametrizer-unknown               --method toppra --parametrizer x  "parametrizer"
cli-max-iter-zero                      --method ocp --max-iter 0         "--max-iter = 0"
cli-max-iter-one                       --method ocp --max-iter 1         "Maximum_Iterations_Exceeded"  (exit 3)
cli-params-missing                     --params nope.toml                "cannot read"
cli-params-bad                         --params (string for a number)    "must be a number"
cli-export-unwritable                  --export /nonexistent/x.csv       "cannot write"
cli-track-hold-negative                track --hold -1                   "--hold = -1.0"
cli-track-damping-nan                  track --damping nan               "--damping = nan"
cli-track-cutoff-negative              track --estimator lowpass1 --velocity-cutoff -5   "--velocity-cutoff = -5.0"
cli-track-samples-zero                 track --estimator average --velocity-samples 0   "samples = 0"
cli-track-lowpass-no-cutoff            track --estimator lowpass1        "cutoff_hz"
cli-track-estimator-unknown            track --estimator nope            "invalid choice"
cli-track-kalman-noise-zero            track --kalman-noise 0            "--kalman-noise = 0.0"
cli-track-kalman-noise-not-kalman      track --estimator difference --kalman-noise 0.1   "applies to --estimator kalman"
cli-track-cutoff-for-kalman            track --estimator kalman --velocity-cutoff 100    "applies to the velocity filters"
cli-track-coulomb-negative             track --coulomb-scale -1          "--coulomb-scale = -1.0"
cli-track-stiffness-zero               track --stiffness-scale 0         "--stiffness-scale = 0.0"
cli-track-stiction-below-one           track --stiction-ratio 0.9        "--stiction-ratio = 0.9"
cli-track-reaction-unknown             track --reaction nope             "invalid choice"
cli-track-gains-unknown                track --gains nope                "invalid choice"
cli-track-units-unknown                track --units nope                "invalid choice"
cli-stability-damping                  stability --damping -1            "damping_ratio"
cli-stability-cutoff                   stability --estimator alpha-beta --velocity-cutoff 0   "--velocity-cutoff = 0.0"
cli-calibrate-workers-zero             calibrate --workers 0             "--workers = 0"
cli-calibrate-params-bad               calibrate --params (bad)          "must be a number"
cli-calibrate-limit-zero               calibrate --limit 0               "--limit = 0"
cli-calibrate-limit-without-out        calibrate --limit 10 (no --out)   "give --out"
cli-calibrate-offset-beyond            calibrate --offset 71280          "--offset = 71280 must be below"
cli-calibrate-scheduler-scheme         calibrate --scheduler nope://h:1  "--scheduler = 'nope://h:1' is not"
cli-stability-params-bad               stability --params (bad)          "must be a number"
cli-report-params-bad                  report --params (bad)             "must be a number"
cli-export-out-missing                 export-c (no --out)               "required: --out"
cli-export-positions-one               export-c --atlas-positions 1      "--atlas-positions = 1"
cli-export-torque-negative             export-c --torque -5              "--torque = -5 mN·m"
cli-export-budget-zero                 export-c --time-budget 0          "--time-budget = 0 %"
cli-export-params-bad                  export-c --params (bad)           "must be a number"
cli-export-unwritable                  export-c --out /proc/x            "cannot write the C export"
cli-report-params-missing              report --params nope.toml         "cannot read"
cli-no-command                         (nothing)                         "required: command"
cli-unknown-command                    nope                              "invalid choice"
cli-pair-from-missing                  --device pair --to-deg 45         "needs --from-deg"
cli-pair-mm-flags                      --device pair --from 5 --to 30    "takes --from-deg"
cli-pair-deg-for-single                --from 5 --to 30 --from-deg 3     "--device pair only"
cli-pair-nan-deg                       --from-deg nan                    "--from-deg = nan°"
cli-pair-out-of-range                  --to-deg 70                       "--to-deg = 70° is outside"
cli-pair-cannot-hold                   --torque 10                       "holding torque_2 at the start"  (exit 3)
cli-spring-outside-range               spring-return, --to-deg 200       "--to-deg = 200° is outside"
cli-spring-too-weak                    spring-return, -40° -> 10°        "holds only 4.015 N"  (exit 3)
cli-spring-one-angle                   spring-return, only --from-deg    "both --from-deg and --to-deg"
cli-spring-mm-flags                    spring-return, --from/--to        "do not apply to --device spring-return"
cli-pair-method-single-only            --method ruckig                   "method 'ruckig' does not plan the pair device"
cli-pair-option-not-for-method         --jerk 100                        "do not apply"
cli-pair-tension-max-negative          --tension-max -1                  "--tension-max = -1 N"
cli-pair-tension-max-below-min         --tension-max 3                   "above min_tension"
cli-pair-params-single-file            --device pair --params (single)   "missing table [pair]"
cli-params-pair-file-for-single        --params (pair file)              "unknown table"
cli-track-pair-mm-flags                track --device pair --from 5      "takes --from-deg"
cli-track-pair-deg-for-single          track --from 5 --to 30 --to-deg 3 "--device pair only"
cli-track-pair-out-of-range            track --device pair --to-deg 70   "--to-deg = 70° is outside"
cli-track-pair-gains-lqr               track --device pair --gains lqr   "single device's schedule"
cli-track-pair-estimator               track --device pair --estimator difference   "pair's Kalman filter"
cli-track-pair-hold-negative           track --device pair --hold -1     "--hold = -1.0"
cli-track-pair-method-single-only      track --device pair --method ruckig   "method 'ruckig' does not plan the pair device"
=====================================  ================================  ==========================

``report --out`` unwritable is tested in tests/analysis/test_report.py (it needs a report run).
"""
from __future__ import annotations

import math
import re

import pytest

from tsa_topp.analysis import registry
from tsa_topp.online import AtlasSpec, plan_online
from tsa_topp.analysis.cli.main import main as cli_main
from tsa_topp.analysis.testbed.controller import ReferenceGains, Sensors
from tsa_topp.analysis.testbed import calibration
from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp.analysis.testbed.facts import Rig
from tsa_topp.analysis.testbed.kalman import KalmanEstimator
from tsa_topp.analysis.testbed.pair_plant import PairPlantConfig
from tsa_topp.analysis.testbed.draws import track_pair_sequence
from tsa_topp.analysis.testbed.pair_simulate import PairSensors, track_pair
from tsa_topp.analysis.testbed.plant import PlantConfig
from tsa_topp.baselines.ruckig_planner import plan_ruckig
from tsa_topp.baselines.toppra_planner import plan_toppra
from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, Limits, TSAParams, Trajectory,
                      Transition, load_toml, plan_phase_plane, save_toml, verify)
from tsa_topp.ocp.planner import OCPPlanner
from tsa_topp.baselines.toppra_pair import plan_toppra_pair
from tsa_topp.pair import (PairLimits, PairParams, PairTrajectory, PairTransition, load_pair_toml,
                           plan_pair_phase_plane, save_pair_toml, verify_pair)
from tsa_topp.pair.ocp import plan_pair_ocp, plan_pair_ocp_jerk
from tsa_topp.pair.ocp.planner import PairOCPPlanner

from tsa_topp.devices import SpringReturnParams, SpringReturnTransition

from ..problems import pair_transition, reference_transition

Invalid, Infeasible = InvalidParameterError, InfeasibleTransitionError
NAN, INF = math.nan, math.inf


def _tr():
    return reference_transition()


_TRAJ = {}


def _ptr():
    return pair_transition(-45.0, 45.0)


def _pair_traj():
    """A planned pair move −45° → +45° (coarse phase plane), planned once."""
    if "pair" not in _TRAJ:
        _TRAJ["pair"] = plan_pair_phase_plane(_ptr(), gridpoints=100)
    return _TRAJ["pair"]


def _traj():
    if "t" not in _TRAJ:
        _TRAJ["t"] = plan_phase_plane(_tr(), gridpoints=200)
    return _TRAJ["t"]


LIBRARY = {
    "params-nan-mass": (lambda: TSAParams(mass=NAN), Invalid, "mass = nan is not finite"),
    "params-negative-mass": (lambda: TSAParams(mass=-1.0), Invalid, r"mass = -1.0 must be > 0"),
    "params-negative-friction": (lambda: TSAParams(payload_viscous=-0.1), Invalid, "payload_viscous = -0.1 must be >= 0"),
    "params-string-length": (lambda: TSAParams(length="169"), Invalid, "length must be a number"),
    "params-none-radius": (lambda: TSAParams(radius=None), Invalid, "radius must be a number"),
    "params-bool-mass": (lambda: TSAParams(mass=True), Invalid, "mass must be a number"),
    "params-inf-stiffness": (lambda: TSAParams(k_axial=INF), Invalid, "k_axial = inf is not finite"),
    "params-radius-above-length": (lambda: TSAParams(radius=0.2), Invalid, "below the string length"),
    "params-negative-load-spring": (lambda: TSAParams(load_stiffness=-1.0), Invalid, "load_stiffness = -1.0 must be >= 0"),
    "params-no-load": (lambda: TSAParams(gravity=0.0), Invalid, "gravity = 0.0 m/s² with load_stiffness = 0 N/m: nothing loads"),
    "spring-negative-rate": (lambda: SpringReturnParams(spring_rate=-0.1), Invalid,
                             "SpringReturnParams.spring_rate = -0.1 must be finite and > 0 N·m/rad"),
    "spring-zero-pulley": (lambda: SpringReturnParams(pulley_radius=0.0), Invalid,
                           "SpringReturnParams.pulley_radius = 0.0 must be finite and > 0 m"),
    "spring-too-weak": (lambda: SpringReturnTransition(0.0, math.pi / 2, SpringReturnParams(spring_rate=0.02)), Infeasible,
                        r"the spring at q = 0° \(the start\) holds only 3.2 N, below T_min = 5 N: ρ T_min ≤ k_s \(q − q₀\)"),
    "spring-outside-range": (lambda: SpringReturnTransition(0.0, math.radians(200.0)), Invalid,
                             r"goal = 200° is outside the joint's range \[-45.38°, 186.6°\]"),
    "spring-no-move": (lambda: SpringReturnTransition(0.5, 0.5), Invalid, "nothing to plan"),
    "spring-cannot-hold": (lambda: SpringReturnTransition(0.0, math.pi / 2, limits=Limits(max_torque=10e-3)), Infeasible,
                           r"spring-return move 0° → 90°: holding torque at the goal .* beyond max_torque = 10 mN·m"),
    "limits-zero-tension": (lambda: Limits(min_tension=0.0), Invalid, "min_tension = 0.0 must be > 0"),
    "limits-inf-torque": (lambda: Limits(max_torque=INF), Invalid, "max_torque = inf is not finite"),
    "limits-nan-speed": (lambda: Limits(max_speed=NAN), Invalid, "max_speed = nan is not finite"),
    "limits-string-torque": (lambda: Limits(max_torque="35e-3"), Invalid, "max_torque must be a number"),
    "transition-nan-start": (lambda: Transition(NAN, 0.03), Invalid, "start = nan must be a finite number"),
    "transition-string-goal": (lambda: Transition(0.005, "30"), Invalid, "goal = '30' must be a finite number"),
    "transition-at-zero": (lambda: Transition(0.0, 0.03), Invalid, r"start = 0 mm .*outside the operating range \[0.1 mm"),
    "transition-beyond-0.3L": (lambda: Transition(0.005, 0.06), Invalid, r"goal = 60 mm .*operating range .*50.7 mm"),
    "transition-no-move": (lambda: Transition(0.005, 0.005), Invalid, "nothing to plan"),
    "transition-params-type": (lambda: Transition(0.005, 0.03, "x"), Invalid, "Transition.params must be a TSAParams, got str"),
    "transition-limits-none": (lambda: Transition(0.005, 0.03, limits=None), Invalid, "Transition.limits must be a Limits"),
    "transition-cannot-hold": (lambda: Transition(0.005, 0.045, limits=Limits(max_torque=20e-3)), Infeasible,
                               r"holding torque at the goal \(45 mm\) is [\d.]+ mN·m, beyond max_torque = 20 mN·m"),
    "transition-tension-above-rest": (lambda: Transition(0.005, 0.03, limits=Limits(min_tension=30.0)), Infeasible,
                                      r"resting tension at the start \(5 mm\) is [\d.]+ N, below min_tension = 30 N"),
    "trajectory-transition-type": (lambda: Trajectory("x", [0.0, 1.0], [[1.0]]), Invalid, "Trajectory.transition must be a Transition"),
    "trajectory-nan-coeffs": (lambda: Trajectory(_tr(), [0.0, 1.0], [[NAN]]), Invalid, "must be finite"),
    "trajectory-breaks-not-increasing": (lambda: Trajectory(_tr(), [0.0, 0.0], [[1.0]]), Invalid, "increase strictly"),
    "trajectory-shapes": (lambda: Trajectory(_tr(), [0.0, 1.0, 2.0], [[1.0]]), Invalid, "breaks of shape"),
    "evaluate-nan": (lambda: _traj().evaluate(NAN), Invalid, "times must be finite"),
    "evaluate-string": (lambda: _traj().evaluate("x"), Invalid, "times must be numbers"),
    "sample-zero-rate": (lambda: _traj().sample(0.0), Invalid, "sample rate = 0.0 Hz must be > 0"),
    "csv-negative-rate": (lambda: _traj().to_csv("/nonexistent/never.csv", rate_hz=-1.0), Invalid, "sample rate = -1.0 Hz"),
    "dense-zero": (lambda: _traj().dense(0), Invalid, "min_samples = 0 must be an integer >= 1"),
    "verify-type": (lambda: verify("x"), Invalid, "trajectory must be a Trajectory, got str"),
    "verify-transition-type": (lambda: verify(_traj(), transition="x"), Invalid, "transition must be a Transition"),
    "verify-negative-tol": (lambda: verify(_traj(), tol=-1.0), Invalid, r"tol = -1.0 must be a number in \[0, 1\)"),
    "registry-unknown-planner": (lambda: registry.plan(_tr(), "nope"), Invalid,
                                 "unknown planner 'nope'; valid: " + ", ".join(registry.planner_names())),
    "phase-plane-gridpoints-3": (lambda: registry.plan(_tr(), "phase-plane", gridpoints=3), Invalid, "gridpoints = 3 must be an integer >= 10"),
    "phase-plane-gridpoints-float": (lambda: registry.plan(_tr(), "phase-plane", gridpoints=100.0), Invalid, "gridpoints = 100.0 must be an integer"),
    "toppra-gridpoints-bool": (lambda: registry.plan(_tr(), "toppra", gridpoints=True), Invalid, "gridpoints = True must be an integer"),
    "toppra-unknown-solver": (lambda: registry.plan(_tr(), "toppra", solver="nope"), Invalid, "unknown toppra solver 'nope'; valid: seidel"),
    "toppra-solver-int": (lambda: registry.plan(_tr(), "toppra", solver=3), Invalid, "unknown toppra solver 3"),
    "toppra-unknown-parametrizer": (lambda: registry.plan(_tr(), "toppra", parametrizer="nope"), Invalid,
                                    "unknown toppra parametrizer 'nope'; valid: ParametrizeConstAccel, ParametrizeSpline"),
    "toppra-zero-iterations": (lambda: plan_toppra(_tr(), max_iterations=0), Invalid, "max_iterations = 0 must be an integer >= 1"),
    "ruckig-zero-jerk": (lambda: registry.plan(_tr(), "ruckig", max_jerk=0.0), Invalid, "max_jerk = 0.0 m/s³ must be finite and > 0"),
    "ruckig-nan-jerk": (lambda: registry.plan(_tr(), "ruckig", max_jerk=NAN), Invalid, "max_jerk = nan"),
    "ruckig-string-jerk": (lambda: registry.plan(_tr(), "ruckig", max_jerk="500"), Invalid, "max_jerk = '500' must be a number"),
    "ruckig-vanishing-jerk": (lambda: registry.plan(_tr(), "ruckig", max_jerk=1e-9), Invalid,
                              r"max_jerk = 1e-09 m/s³ is outside \[1e-06, 1e\+09\] m/s³"),
    "ruckig-huge-jerk": (lambda: registry.plan(_tr(), "ruckig", max_jerk=1e10), Invalid, r"max_jerk = 1e\+10 m/s³ is outside"),
    "ruckig-rtol": (lambda: plan_ruckig(_tr(), rtol=0.5), Invalid, r"rtol = 0.5 must be a number in \(0, 0.1\]"),
    "ruckig-expand-string": (lambda: plan_ruckig(_tr(), expand="no"), Invalid, "expand = 'no' must be True or False"),
    "ocp-intervals-5": (lambda: registry.plan(_tr(), "ocp", intervals=5), Invalid, "intervals = 5 must be an integer >= 10"),
    "ocp-intervals-float": (lambda: registry.plan(_tr(), "ocp", intervals=10.0), Invalid, "intervals = 10.0 must be an integer"),
    "ocp-negative-weight": (lambda: registry.plan(_tr(), "ocp", smoothing_weight=-1.0), Invalid, "smoothing_weight = -1.0 must be finite and >= 0"),
    "ocp-nan-weight": (lambda: registry.plan(_tr(), "ocp-jerk", smoothing_weight=NAN), Invalid, "smoothing_weight = nan"),
    "ocp-string-weight": (lambda: registry.plan(_tr(), "ocp-jerk", smoothing_weight="1e-7"), Invalid, "smoothing_weight = '1e-7' must be a number"),
    "ocp-zero-budget": (lambda: registry.plan(_tr(), "ocp-jerk", time_budget=0.0), Invalid, r"time_budget = 0.0 must be in \(0, 10\]"),
    "ocp-huge-budget": (lambda: registry.plan(_tr(), "ocp", time_budget=11.0), Invalid, r"time_budget = 11.0 must be in \(0, 10\]"),
    "ocp-string-budget": (lambda: registry.plan(_tr(), "ocp-jerk", time_budget="5%"), Invalid, "time_budget = '5%' must be a number"),
    "ocp-budget-and-weight": (lambda: registry.plan(_tr(), "ocp-jerk", time_budget=0.05, smoothing_weight=4e-7), Invalid,
                              r"give either time_budget \(0.05\) or smoothing_weight \(4e-07\), not both"),
    "ocp-budget-too-tight": (lambda: registry.plan(_tr(), "ocp-jerk", time_budget=0.005), Infeasible,
                             r"time_budget = 0.005 \(0.5 %\) is too tight for ocp-jerk at N = 100: no plan within .* ms keeps the limits"),
    "ocp-unknown-solver": (lambda: registry.plan(_tr(), "ocp", solver="snopt"), Invalid, "OCP solver 'snopt' unknown; valid: ipopt, fatrop"),
    "ocp-zero-max-iter": (lambda: registry.plan(_tr(), "ocp", max_iter=0), Invalid, "max_iter = 0 must be an integer >= 1"),
    "ocp-float-max-iter": (lambda: registry.plan(_tr(), "ocp-jerk", max_iter=2.5), Invalid, "max_iter = 2.5 must be an integer"),
    "ocp-warm-start-type": (lambda: registry.get_planner("ocp").function(_tr(), warm_start="x"), Invalid, "warm_start must be a Trajectory"),
    "online-zero-budget": (lambda: plan_online(_tr(), time_budget=0.0), Invalid, r"time_budget = 0.0 must be in \(0, 10\]"),
    "online-unknown-check": (lambda: plan_online(_tr(), check="fast"), Invalid,
                             "check = 'fast' is unknown; valid: sampled, dense"),
    "online-atlas-type": (lambda: plan_online(_tr(), atlas=(7, 25)), Invalid, "atlas spec must be an AtlasSpec, got tuple"),
    "online-dilation-below-one": (lambda: plan_online(_tr(), max_dilation=0.9), Invalid,
                                  "max_dilation = 0.9 must be finite and >= 1"),
    "online-dilation-huge": (lambda: plan_online(_tr(), max_dilation=3.0), Invalid,
                             r"max_dilation = 3.0 must be in \[1, 2\]"),
    "online-atlas-one-position": (lambda: AtlasSpec(positions=1), Invalid, "AtlasSpec.positions = 1 must be an integer >= 2"),
    "online-atlas-zero-twist": (lambda: AtlasSpec(min_twist=0.0), Invalid, "AtlasSpec.min_twist = 0.0 must be finite and > 0"),
    "ocp-jerk-negative-jerk": (lambda: registry.plan(_tr(), "ocp-jerk", max_jerk=-1.0), Invalid, "max_jerk = -1.0 m/s³ must be finite and > 0"),
    "ocp-planner-params-type": (lambda: OCPPlanner("x", Limits()), Invalid, "params must be a TSAParams, got str"),
    "ocp-planner-other-limits": (lambda: OCPPlanner(TSAParams(), Limits(), 20).solve(_tr().with_limits(Limits(max_torque=40e-3))),
                                 Invalid, "params/limits differ"),
    "plant-negative-damping": (lambda: PlantConfig(damping_ratio=-1.0), Invalid, "damping_ratio = -1.0 must be finite and >= 0"),
    "plant-string-damping": (lambda: PlantConfig(damping_ratio="x"), Invalid, "damping_ratio = 'x' must be finite and >= 0"),
    "plant-zero-saturation": (lambda: PlantConfig(max_torque=0.0), Invalid, r"max_torque = 0.0 must be a number > 0 N·m"),
    "plant-params-type": (lambda: PlantConfig(params="x"), Invalid, "PlantConfig.params must be a TSAParams"),
    "plant-negative-coulomb-scale": (lambda: PlantConfig(coulomb_scale=-1.0), Invalid, "coulomb_scale = -1.0 must be finite and >= 0"),
    "plant-unknown-reaction": (lambda: PlantConfig(reaction="x"), Invalid, "reaction = 'x'; valid: potential, E7"),
    "sensors-negative-counts": (lambda: Sensors(counts_per_rev=-1), Invalid, "counts_per_rev = -1 must be finite and >= 0"),
    "sensors-estimator-type": (lambda: Sensors(estimator="kalman"), Invalid,
                               "Sensors.estimator must be a VelocityEstimator or a KalmanEstimator, got str"),
    "estimator-unknown": (lambda: VelocityEstimator("x"), Invalid, "velocity estimator 'x'; valid: difference"),
    "estimator-lowpass-without-cutoff": (lambda: VelocityEstimator("lowpass1"), Invalid, "needs cutoff_hz > 0, got None"),
    "estimator-nan-cutoff": (lambda: VelocityEstimator("lowpass1", NAN), Invalid, "cutoff_hz = nan must be finite and > 0 Hz"),
    "estimator-zero-samples": (lambda: VelocityEstimator("average", samples=0), Invalid, "samples = 0 must be an int >= 1"),
    "kalman-zero-noise": (lambda: KalmanEstimator(disturbance_noise=0.0), Invalid,
                          "disturbance_noise = 0.0 must be finite and > 0"),
    "kalman-string-noise": (lambda: KalmanEstimator(disturbance_noise="x"), Invalid, "disturbance_noise = 'x' must be finite"),
    "kalman-negative-measurement-noise": (lambda: KalmanEstimator(X_noise=-1e-6), Invalid, "X_noise = -1e-06 must be finite and > 0"),
    "kalman-nan-damping": (lambda: KalmanEstimator(damping_ratio=NAN), Invalid, "damping_ratio = nan must be finite and >= 0"),
    "kalman-disturbances-type": (lambda: KalmanEstimator(disturbances=1), Invalid, "disturbances = 1 must be True or False"),
    "rig-unknown-units": (lambda: Rig(units="x"), Invalid, "gain units 'x'; valid: mNm-Jm"),
    "rig-estimator-type": (lambda: Rig(estimator="kalman"), Invalid, "Rig.estimator must be a VelocityEstimator or a KalmanEstimator"),
    "rig-negative-stiffness": (lambda: Rig(stiffness_scale=-1.0), Invalid, "stiffness_scale = -1.0 must be finite and > 0"),
    "rig-stiction-below-one": (lambda: Rig(stiction_ratio=0.5), Invalid, "stiction_ratio = 0.5 must be finite and >= 1"),
    "calibration-unknown-estimator": (lambda: calibration.estimator_named("x"), Invalid, "estimator 'x'; valid: difference"),
    "calibration-grid-keys": (lambda: calibration.sweep(grid={"units": ("mm-mNm",)}), Invalid, "do not match"),
    "gains-unknown-units": (lambda: ReferenceGains(units="x"), Invalid, "gain units 'x'; valid: mNm-Jm"),
    "pair-params-negative-pulley": (lambda: PairParams(pulley_radius=-0.01), Invalid, "pulley_radius = -0.01 must be > 0"),
    "pair-params-nan-gravity": (lambda: PairParams(gravity_torque=NAN), Invalid, "gravity_torque = nan is not finite"),
    "pair-params-rest-beyond-0.3L": (lambda: PairParams(rest_contraction=0.06), Invalid,
                                     r"rest_contraction = 60 mm must be inside the operating range .* of string 1"),
    "pair-params-angle-order": (lambda: PairParams(min_angle=1.0, max_angle=0.0), Invalid,
                                "min_angle = 1.0 rad must be below max_angle = 0.0 rad"),
    "pair-params-tsa-type": (lambda: PairParams(tsa_1="x"), Invalid, "PairParams.tsa_1 must be a TSAParams, got str"),
    "pair-limits-side-type": (lambda: PairLimits(side_1="x"), Invalid, "PairLimits.side_1 must be a Limits"),
    "pair-limits-max-below-min": (lambda: PairLimits(max_tension_1=3.0), Invalid,
                                  "max_tension_1 = 3 N must be above min_tension = 5 N"),
    "pair-limits-max-nan": (lambda: PairLimits(max_tension_2=NAN), Invalid, "max_tension_2 must be a number"),
    "pair-transition-nan-start": (lambda: PairTransition(NAN, 0.5), Invalid, "start = nan must be a finite number"),
    "pair-transition-out-of-range": (lambda: PairTransition(0.0, 1.2), Invalid,
                                     r"goal = 1.2 rad \(68.75°\) is outside the admissible joint range .* the joint range ends"),
    "pair-transition-released": (lambda: PairTransition(0.0, 1.2, PairParams(rest_contraction=12.6e-3, max_angle=1.5)),
                                 Invalid, "beyond 1 rad .* string 2 would be released below 0.1 mm"),
    "pair-transition-no-move": (lambda: PairTransition(0.3, 0.3), Invalid, "nothing to plan"),
    "pair-transition-params-type": (lambda: PairTransition(0.0, 0.5, "x"), Invalid, "params must be a PairParams"),
    "pair-transition-cannot-hold": (lambda: PairTransition(0.0, 0.8, PairParams(gravity_torque=0.52)), Infeasible,
                                    r"holding torque_1 at the goal \(0.8 rad .* beyond max_torque_1 = 35 mN·m"),
    "pair-transition-cannot-hold-tmax": (lambda: PairTransition(0.0, 0.8, limits=PairLimits(max_tension_1=20.0)),
                                         Infeasible, r"holding tension_1 at the goal .* beyond max_tension_1 = 20 N"),
    "pair-trajectory-transition-type": (lambda: PairTrajectory("x", [0.0, 1.0], [[1.0]], [[5.0]]), Invalid,
                                        "transition must be a PairTransition"),
    "pair-trajectory-tension-shape": (lambda: PairTrajectory(_ptr(), [0.0, 1.0], [[0.1]], [[5.0, 6.0]]), Invalid,
                                      r"tension_coeffs must have shape \(deg\+1, 1\)"),
    "pair-verify-type": (lambda: verify_pair("x"), Invalid, "trajectory must be a PairTrajectory, got str"),
    "pair-registry-unknown-planner": (lambda: registry.plan_pair(_ptr(), "nope"), Invalid,
                                      "unknown pair planner 'nope'; valid: " + ", ".join(registry.pair_planner_names())),
    "pair-phase-plane-policy": (lambda: plan_pair_phase_plane(_ptr(), policy="x"), Invalid,
                                "co-contraction policy 'x' unknown; valid: optimal, min-tension"),
    "pair-ocp-negative-tension-rate": (lambda: plan_pair_ocp_jerk(_ptr(), intervals=10, tension_rate_weight=-1.0), Invalid,
                                       "tension_rate_weight = -1.0 must be finite and >= 0"),
    "pair-ocp-solver": (lambda: plan_pair_ocp(_ptr(), solver="fatrop"), Invalid, "pair OCP solver 'fatrop' unknown; valid: ipopt"),
    "pair-ocp-warm-start-type": (lambda: plan_pair_ocp(_ptr(), intervals=10, warm_start="x"), Invalid,
                                 "warm_start must be a PairTrajectory"),
    "pair-ocp-planner-other-limits": (lambda: PairOCPPlanner(PairParams(), PairLimits(), 10).solve(
        _ptr().with_limits(PairLimits.both(Limits(max_torque=30e-3)))), Invalid, "params/limits differ"),
    "pair-toppra-gridpoints": (lambda: plan_toppra_pair(_ptr(), gridpoints=3), Invalid, "gridpoints = 3 must be an integer >= 10"),
    "pair-plant-params-type": (lambda: PairPlantConfig(params="x"), Invalid, "PairPlantConfig.params must be a PairParams"),
    "pair-plant-damping-negative": (lambda: PairPlantConfig(damping_ratio=-1.0), Invalid,
                                    r"PlantConfig.damping_ratio = -1.0 must be finite and >= 0"),
    "pair-sensors-velocity-filter": (lambda: PairSensors(estimator=VelocityEstimator()), Invalid,
                                     "PairSensors.estimator must be a KalmanEstimator"),
    "pair-sensors-joint-step-negative": (lambda: PairSensors(joint_step=-1e-3), Invalid,
                                         r"PairSensors.joint_step = -0.001 must be finite and >= 0 rad"),
    "pair-track-hold-negative": (lambda: track_pair(_pair_traj(), hold=-1.0), Invalid, r"hold = -1.0 must be finite and >= 0 s"),
    "pair-track-sequence-gap": (lambda: track_pair_sequence([_pair_traj(), _pair_traj()]), Invalid,
                                r"trajectory 2 starts at -0.785398 rad but trajectory 1 ends at 0.785398 rad"),
}


@pytest.mark.parametrize("case", list(LIBRARY))
def test_library_input_is_a_typed_error_naming_value_and_bound(case):
    call, error, match = LIBRARY[case]
    with pytest.raises(error, match=match) as info:
        call()
    assert type(info.value) is error and "\n" not in str(info.value)


@pytest.mark.parametrize("name", registry.planner_names())
def test_every_planner_refuses_what_is_not_a_transition(name):
    with pytest.raises(InvalidParameterError, match="transition must be a Transition, got str"):
        registry.get_planner(name).function("x")


@pytest.mark.parametrize("name", registry.planner_names())
def test_every_planner_refuses_an_option_it_does_not_take(name):
    with pytest.raises(InvalidParameterError, match=rf"option\(s\) bogus do not apply to method '{name}' \(accepted: "):
        registry.plan(_tr(), name, bogus=1)


@pytest.mark.parametrize("name", registry.pair_planner_names())
def test_every_pair_planner_refuses_what_is_not_a_pair_transition(name):
    with pytest.raises(InvalidParameterError, match="transition must be a PairTransition, got str"):
        registry.get_pair_planner(name).function("x")
    with pytest.raises(InvalidParameterError, match="transition must be a PairTransition, got Transition"):
        registry.get_pair_planner(name).function(_tr())


@pytest.mark.parametrize("name", registry.pair_planner_names())
def test_every_pair_planner_refuses_an_option_it_does_not_take(name):
    with pytest.raises(InvalidParameterError, match=rf"option\(s\) bogus do not apply to method '{name}' \(accepted: "):
        registry.plan_pair(_ptr(), name, bogus=1)


# --------------------------------------------------------------------------- TOML
def _edit(old: str, new: str):
    return lambda s: s.replace(old, new)


TOML = {
    "toml-missing-key": (_edit("mass_kg = 2.05\n", ""), r"missing key\(s\) in \[tsa\]: mass_kg"),
    "toml-string-for-number": (_edit("mass_kg = 2.05", 'mass_kg = "2 kg"'), r"TSAParams.mass must be a number, got '2 kg' \(str\)"),
    "toml-negative": (_edit("mass_kg = 2.05", "mass_kg = -2.05"), "mass = -2.05 must be > 0"),
    "toml-nan": (_edit("mass_kg = 2.05", "mass_kg = nan"), "mass = nan is not finite"),
    "toml-inf": (lambda s: re.sub(r"k_axial_N = .*", "k_axial_N = inf", s), "k_axial = inf is not finite"),
    "toml-bool": (_edit("mass_kg = 2.05", "mass_kg = true"), r"mass must be a number, got True"),
    "toml-unknown-key": (_edit("mass_kg", "mass_g"), r"unknown key\(s\) in \[tsa\]: mass_g; valid: length_m"),
    "toml-unknown-table": (lambda s: s + "[extra]\n", "unknown table"),
    "toml-limits-missing-key": (lambda s: re.sub(r"min_tension_N = .*\n", "", s), r"missing key\(s\) in \[limits\]: min_tension_N"),
    "toml-limits-negative": (lambda s: re.sub(r"max_torque_Nm = .*", "max_torque_Nm = -0.035", s), "max_torque = -0.035 must be > 0"),
    "toml-syntax": (_edit("[tsa]", "[tsa"), "not valid TOML"),
}


def _param_file(tmp_path, edit=None):
    f = tmp_path / "p.toml"
    save_toml(f, TSAParams(), Limits())
    if edit is not None:
        f.write_text(edit(f.read_text()))
    return f


@pytest.mark.parametrize("case", list(TOML))
def test_bad_parameter_file_is_a_typed_error_naming_file_key_and_value(tmp_path, case):
    edit, match = TOML[case]
    f = _param_file(tmp_path, edit)
    with pytest.raises(InvalidParameterError, match=match) as info:
        load_toml(f)
    assert str(info.value).startswith(str(f))


def _pair_file(tmp_path, edit=None, params=None):
    f = tmp_path / "pair.toml"
    save_pair_toml(f, params or PairParams(), PairLimits(max_tension_1=60.0, max_tension_2=60.0))
    if edit is not None:
        f.write_text(edit(f.read_text()))
    return f


PAIR_TOML = {
    "pair-toml-mixed-tables": (lambda s: s + "\n[tsa_1]\nlength_m = 0.169\n", r"\[tsa\] \(both sides\) and \[tsa_1\]/\[tsa_2\] .* cannot be mixed"),
    "pair-toml-one-side": (lambda s: s.replace("[tsa]", "[tsa_1]"), r"missing table \[tsa_2\]"),
    "pair-toml-payload-key": (lambda s: s.replace("[tsa]\n", "[tsa]\nmass_kg = 2.05\n"),
                              r"unknown key\(s\) in \[tsa\]: mass_kg; valid: length_m.* the joint's inertia"),
    "pair-toml-missing-key": (lambda s: re.sub(r"gravity_torque_Nm = .*\n", "", s), r"missing key\(s\) in \[pair\]: gravity_torque_Nm"),
    "pair-toml-negative-pulley": (lambda s: s.replace("pulley_radius_m = 0.0125", "pulley_radius_m = -0.0125"),
                                  "pulley_radius = -0.0125 must be > 0"),
    "pair-toml-max-tension-string": (lambda s: s.replace("max_tension_N = 60.0", 'max_tension_N = "60"'),
                                     "max_tension_1 must be a number"),
    "pair-toml-unknown-table": (lambda s: s + "\n[joint]\n", r"unknown table\(s\) joint; valid"),
}


@pytest.mark.parametrize("case", list(PAIR_TOML))
def test_bad_pair_parameter_file_is_a_typed_error_naming_file_table_and_key(tmp_path, case):
    edit, match = PAIR_TOML[case]
    f = _pair_file(tmp_path, edit)
    with pytest.raises(InvalidParameterError, match=match) as info:
        load_pair_toml(f)
    assert str(info.value).startswith(str(f)) and "\n" not in str(info.value)


def test_a_single_device_file_is_not_a_pair_file(tmp_path):  # pair-toml-single-device-file
    f = _param_file(tmp_path)
    with pytest.raises(InvalidParameterError, match=r"missing table \[pair\] .* a single-device file"):
        load_pair_toml(f)


def test_toml_missing_file(tmp_path):
    with pytest.raises(InvalidParameterError, match=r"nope.toml: cannot read parameter file \(No such file"):
        load_toml(tmp_path / "nope.toml")


# --------------------------------------------------------------------------- CLI
PLAN = ["plan", "--from", "5", "--to", "30"]
TRACK = ["track", "--from", "5", "--to", "30"]
PAIR = ["plan", "--device", "pair", "--from-deg", "-45", "--to-deg", "45"]
TRACK_PAIR = ["track", "--device", "pair", "--from-deg", "-45", "--to-deg", "45"]
BAD_FILE = "@bad"  # replaced by a parameter file with a string for a number
SINGLE_FILE = "@single"  # a valid single-device file
PAIR_FILE = "@pair"  # a valid pair file

CLI = {
    "cli-from-not-a-number": (["plan", "--from", "x", "--to", "30"], "argument --from: invalid float value: 'x'"),
    "cli-from-missing": (["plan", "--to", "30"], "the following arguments are required: --from"),
    "cli-from-nan": (["plan", "--from", "nan", "--to", "30"], "--from = nan mm must be a finite number"),
    "cli-to-beyond": (["plan", "--from", "5", "--to", "60"], "--to = 60 mm (35.5% contraction) is outside the operating range"),
    "cli-same-ends": (["plan", "--from", "5", "--to", "5"], "nothing to plan"),
    "cli-torque-negative": (PLAN + ["--torque", "-5"], "--torque = -5 mN·m must be finite and > 0"),
    "cli-torque-nan": (PLAN + ["--torque", "nan"], "--torque = nan mN·m must be finite and > 0"),
    "cli-torque-cannot-hold": (PLAN + ["--torque", "10"], "holding torque at the goal"),
    "cli-speed-zero": (PLAN + ["--speed", "0"], "--speed = 0 rad/s must be finite and > 0"),
    "cli-speed-inf": (PLAN + ["--speed", "inf"], "--speed = inf rad/s must be finite and > 0"),
    "cli-tension-negative": (PLAN + ["--tension-min", "-1"], "--tension-min = -1 N must be finite and > 0"),
    "cli-tension-above-rest": (["plan", "--from", "30", "--to", "5", "--tension-min", "25"], "below min_tension = 25 N"),
    "cli-method-unknown": (PLAN + ["--method", "nope"], "argument --method: invalid choice: 'nope'"),
    "cli-gridpoints-small": (PLAN + ["--gridpoints", "3"], "--gridpoints = 3 must be an integer >= 10"),
    "cli-gridpoints-float": (PLAN + ["--gridpoints", "2.5"], "argument --gridpoints: invalid int value: '2.5'"),
    "cli-option-not-for-method": (PLAN + ["--intervals", "50"], "do not apply to method 'phase-plane'"),
    "cli-intervals-small": (PLAN + ["--method", "ocp", "--intervals", "5"], "--intervals = 5 must be an integer >= 10"),
    "cli-smoothing-negative": (PLAN + ["--method", "ocp", "--smoothing", "-1"], "--smoothing = -1.0"),
    "cli-budget-zero": (PLAN + ["--method", "ocp-jerk", "--time-budget", "0"], "--time-budget = 0 % must be in (0, 1000] %"),
    "cli-budget-not-a-number": (PLAN + ["--method", "ocp-jerk", "--time-budget", "x"], "argument --time-budget: invalid percentage: 'x'"),
    "cli-budget-and-smoothing": (PLAN + ["--method", "ocp-jerk", "--time-budget", "5", "--smoothing", "1e-7"],
                                 "give either --time-budget or --smoothing, not both"),
    "cli-budget-for-phase-plane": (PLAN + ["--time-budget", "5"], "time_budget do not apply to method 'phase-plane'"),
    "cli-jerk-zero": (PLAN + ["--method", "ruckig", "--jerk", "0"], "--jerk = 0.0 m/s³"),
    "cli-jerk-vanishing": (PLAN + ["--method", "ruckig", "--jerk", "1e-9"], r"--jerk = 1e-09 m/s³ is outside"),
    "cli-solver-unknown": (PLAN + ["--method", "ocp", "--solver", "snopt"], "OCP solver 'snopt' unknown"),
    "cli-parametrizer-unknown": (PLAN + ["--method", "toppra", "--parametrizer", "x"], "unknown toppra parametrizer 'x'"),
    "cli-max-iter-zero": (PLAN + ["--method", "ocp", "--max-iter", "0"], "--max-iter = 0 must be an integer >= 1"),
    "cli-max-iter-one": (PLAN + ["--method", "ocp", "--max-iter", "1"], "status Maximum_Iterations_Exceeded after 1 iterations"),
    "cli-params-missing": (PLAN + ["--params", "/nonexistent/nope.toml"], "cannot read parameter file"),
    "cli-params-bad": (PLAN + ["--params", BAD_FILE], "mass must be a number"),
    "cli-export-unwritable": (PLAN + ["--export", "/nonexistent/dir/x.csv"], "cannot write /nonexistent/dir/x.csv"),
    "cli-track-hold-negative": (["track", "--from", "5", "--to", "30", "--hold", "-1"], "--hold = -1.0 must be finite and >= 0 s"),
    "cli-track-damping-nan": (["track", "--from", "5", "--to", "30", "--damping", "nan"], "--damping = nan must be finite"),
    "cli-track-cutoff-negative": (TRACK + ["--estimator", "lowpass1", "--velocity-cutoff", "-5"],
                                  "--velocity-cutoff = -5.0 must be finite and > 0 Hz"),
    "cli-track-samples-zero": (TRACK + ["--estimator", "average", "--velocity-samples", "0"],
                               "--velocity-samples = 0 must be an int >= 1"),
    "cli-track-lowpass-no-cutoff": (TRACK + ["--estimator", "lowpass1"], "needs cutoff_hz > 0"),
    "cli-track-estimator-unknown": (TRACK + ["--estimator", "nope"], "argument --estimator/--velocity: invalid choice: 'nope'"),
    "cli-track-kalman-noise-zero": (TRACK + ["--kalman-noise", "0"], "--kalman-noise = 0.0 must be finite and > 0"),
    "cli-track-kalman-noise-not-kalman": (TRACK + ["--estimator", "difference", "--kalman-noise", "0.1"],
                                          "--kalman-noise applies to --estimator kalman, not difference"),
    "cli-track-cutoff-for-kalman": (TRACK + ["--estimator", "kalman", "--velocity-cutoff", "100"],
                                    "--velocity-cutoff applies to the velocity filters"),
    "cli-track-coulomb-negative": (TRACK + ["--coulomb-scale", "-1"], "--coulomb-scale = -1.0 must be finite and >= 0"),
    "cli-track-stiffness-zero": (TRACK + ["--stiffness-scale", "0"], "--stiffness-scale = 0.0 must be finite and > 0"),
    "cli-track-stiction-below-one": (TRACK + ["--stiction-ratio", "0.9"], "--stiction-ratio = 0.9 must be finite and >= 1"),
    "cli-track-reaction-unknown": (TRACK + ["--reaction", "nope"], "argument --reaction: invalid choice: 'nope'"),
    "cli-track-gains-unknown": (["track", "--from", "5", "--to", "30", "--gains", "nope"], "argument --gains: invalid choice"),
    "cli-track-units-unknown": (["track", "--from", "5", "--to", "30", "--units", "nope"], "argument --units: invalid choice"),
    "cli-stability-damping": (["stability", "--damping", "-1"], "--damping = -1.0 must be finite and >= 0"),
    "cli-stability-cutoff": (["stability", "--estimator", "alpha-beta", "--velocity-cutoff", "0"],
                             "--velocity-cutoff = 0.0 must be finite and > 0 Hz"),
    "cli-calibrate-workers-zero": (["calibrate", "--workers", "0", "--out", "@out"], "--workers = 0 must be an integer >= 1"),
    "cli-calibrate-params-bad": (["calibrate", "--params", BAD_FILE, "--out", "@out"], "mass must be a number"),
    "cli-calibrate-limit-zero": (["calibrate", "--limit", "0", "--out", "@out"], "--limit = 0 must be an integer >= 1"),
    "cli-calibrate-limit-without-out": (["calibrate", "--limit", "10"], "--limit/--offset judge a slice of the grid: give --out"),
    "cli-calibrate-offset-beyond": (["calibrate", "--offset", "71280", "--limit", "1", "--out", "@out"],
                                    "--offset = 71280 must be below the grid's 71280 configurations"),
    "cli-calibrate-scheduler-scheme": (["calibrate", "--scheduler", "nope://h:1", "--out", "@out"],
                                       "--scheduler = 'nope://h:1' is not a scheduler address (unknown address scheme"),
    "cli-stability-params-bad": (["stability", "--params", BAD_FILE], "mass must be a number"),
    "cli-report-params-bad": (["report", "--params", BAD_FILE, "--out", "@out"], "mass must be a number"),
    "cli-report-params-missing": (["report", "--params", "/nonexistent/nope.toml", "--out", "@out"], "cannot read"),
    "cli-export-out-missing": (["export-c"], "the following arguments are required: --out"),
    "cli-export-positions-one": (["export-c", "--out", "@out", "--atlas-positions", "1"],
                                 "--atlas-positions = 1 must be an integer >= 2"),
    "cli-export-torque-negative": (["export-c", "--out", "@out", "--torque", "-5"], "--torque = -5 mN·m must be finite and > 0"),
    "cli-export-budget-zero": (["export-c", "--out", "@out", "--time-budget", "0"], "--time-budget = 0 % must be in (0, 1000] %"),
    "cli-export-params-bad": (["export-c", "--out", "@out", "--params", BAD_FILE], "mass must be a number"),
    "cli-export-unwritable": (["export-c", "--out", "/proc/tsa-topp-export"], "cannot write the C export to /proc/tsa-topp-export"),
    "cli-pair-from-missing": (["plan", "--device", "pair", "--to-deg", "45"], "--device pair needs --from-deg [deg]"),
    "cli-pair-mm-flags": (["plan", "--device", "pair", "--from", "5", "--to", "30"], "--device pair takes --from-deg/--to-deg"),
    "cli-pair-deg-for-single": (PLAN + ["--from-deg", "3"], "apply to --device pair only"),
    "cli-pair-nan-deg": (PAIR + ["--from-deg", "nan"], "--from-deg = nan° must be a finite number"),
    "cli-pair-out-of-range": (PAIR + ["--to-deg", "70"], "--to-deg = 70° is outside the admissible joint range"),
    "cli-pair-cannot-hold": (PAIR + ["--torque", "10"], "holding torque_2 at the start (-0.7854 rad (-45°)) is 10.07 mN·m"),
    "cli-pair-method-single-only": (PAIR + ["--method", "ruckig"], "method 'ruckig' does not plan the pair device (it plans: single, spring-return)"),
    "cli-pair-option-not-for-method": (PAIR + ["--jerk", "100"], "option(s) max_jerk do not apply to method 'phase-plane'"),
    "cli-pair-tension-max-negative": (PAIR + ["--tension-max", "-1"], "--tension-max = -1 N must be finite and > 0"),
    "cli-pair-tension-max-below-min": (PAIR + ["--tension-max", "3"], "max_tension_1 = 3 N must be above min_tension = 5 N"),
    "cli-pair-params-single-file": (PAIR + ["--params", SINGLE_FILE], "missing table [pair]"),
    "cli-params-pair-file-for-single": (PLAN + ["--params", PAIR_FILE], "unknown table(s) pair"),
    "cli-track-pair-mm-flags": (["track", "--device", "pair", "--from", "5", "--to", "30"], "--device pair takes --from-deg/--to-deg"),
    "cli-track-pair-deg-for-single": (TRACK + ["--to-deg", "3"], "apply to --device pair only"),
    "cli-track-pair-out-of-range": (TRACK_PAIR + ["--to-deg", "70"], "--to-deg = 70° is outside the admissible joint range"),
    "cli-track-pair-gains-lqr": (TRACK_PAIR + ["--gains", "lqr"], "--gains lqr is the single device's schedule"),
    "cli-track-pair-estimator": (TRACK_PAIR + ["--estimator", "difference"], "runs the pair's Kalman filter"),
    "cli-track-pair-hold-negative": (TRACK_PAIR + ["--hold", "-1"], "--hold = -1.0 must be finite and >= 0 s"),
    "cli-track-pair-method-single-only": (TRACK_PAIR + ["--method", "ruckig"], "method 'ruckig' does not plan the pair device (it plans: single, spring-return)"),
    "cli-spring-outside-range": (["plan", "--device", "spring-return", "--from-deg", "0", "--to-deg", "200"],
                                 "--to-deg = 200° is outside the joint's range"),
    "cli-spring-too-weak": (["plan", "--device", "spring-return", "--from-deg", "-40", "--to-deg", "10"],
                            "the spring at q = -40° (the start) holds only 4.015 N, below T_min = 5 N"),
    "cli-spring-one-angle": (["plan", "--device", "spring-return", "--from-deg", "5"], "both --from-deg and --to-deg"),
    "cli-spring-mm-flags": (["plan", "--device", "spring-return", "--from", "5", "--to", "30"],
                            "do not apply to --device spring-return"),
    "cli-no-command": ([], "the following arguments are required: command"),
    "cli-unknown-command": (["nope"], "argument command: invalid choice: 'nope'"),
}


#: rows whose move is infeasible or refused by its planner: exit 3 (analysis/cli/exit_codes.py)
REFUSED = {"cli-torque-cannot-hold", "cli-tension-above-rest", "cli-max-iter-one", "cli-pair-cannot-hold",
           "cli-spring-too-weak"}


def _run(capsys, argv) -> tuple[int, str, str]:
    try:
        code = cli_main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("case", list(CLI))
def test_bad_cli_input_is_one_line_and_exit_2_or_3(tmp_path, capsys, case):
    argv, needle = CLI[case]
    files = {BAD_FILE: _param_file(tmp_path, _edit("mass_kg = 2.05", 'mass_kg = "2 kg"')), "@out": tmp_path / "out"}
    if SINGLE_FILE in argv or PAIR_FILE in argv:
        (tmp_path / "ok").mkdir()
        files.update({SINGLE_FILE: _param_file(tmp_path / "ok"), PAIR_FILE: _pair_file(tmp_path / "ok")})
    argv = [str(files[a]) if a in files else a for a in argv]
    code, out, err = _run(capsys, argv)
    assert code == (3 if case in REFUSED else 2) and out == "", (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
    assert lines[0].startswith("tsa-topp")
    assert not (tmp_path / "out").exists()  # a bad report run leaves nothing behind


def test_the_table_lists_every_case():
    doc = __doc__
    ids = set(LIBRARY) | set(TOML) | set(PAIR_TOML) | set(CLI) | {"toml-missing-file", "pair-toml-single-device-file"}
    missing = sorted(i for i in ids if not re.search(rf"^{re.escape(i)}\s", doc, re.M))
    assert not missing, f"cases not in the module docstring: {missing}"
    listed = set(re.findall(r"^([a-z][a-z0-9.\-]+(?:\[<name>\])?)\s{2,}", doc, re.M)) - {"id"}
    extra = sorted(i for i in listed if i not in ids and not i.endswith("[<name>]"))
    assert not extra, f"docstring rows without a case: {extra}"
