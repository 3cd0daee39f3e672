#!/usr/bin/env bash
# Regenerates the shipped gait files with the project's own command (run from the repo root):
#   bash gaits/make_gaits.sh [default|basin10|mincot|pp|pp-slope5|var|var-chain|friction|table3|table3-10pct|compass|hopper|walker|five-link|five-link-hzd|five-link-hzd-mincot|swing-pd|swing-bezier|metrics|all]
# Each file's provenance repeats its command.
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-all}" in
  default|basin10|mincot|pp|pp-slope5|var|var-chain|friction|table3|table3-10pct|compass|hopper|walker|five-link|five-link-hzd|five-link-hzd-mincot|swing-pd|swing-bezier|metrics|all) ;;
  *) echo "make_gaits.sh: unknown target '$1'; expected default, basin10, mincot, pp, pp-slope5," \
       "var, var-chain, friction, table3, table3-10pct, compass, hopper, walker, five-link, five-link-hzd," \
       "five-link-hzd-mincot, swing-pd, swing-bezier, metrics or all" >&2; exit 2 ;;
esac
# The constraints of the pole-placement gaits (pp, pp-slope5): one family, level and uphill.
PP="--min-duration stance=0.052 --clearance 0.1 --lift-acceleration 150 --max-iter 1000"
case "${1:-all}" in
  basin10|all)
    # The widest-basin gaits (COT 2.62 level, 3.01 at 5 deg; the defaults until the
    # least-effort pole placement): first found by `--starts 6 --seed 2` (level) and
    # continuation to 5 deg at commit ac25d53. Pole placement and DLQR bring them back from
    # x* (1 +- 10 %). Re-solved from themselves under the DLQR check, which stays on record.
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_basin10.json \
      --robust 0.05 --robust-controller controllers/dlqr.yaml -o gaits/running_level_basin10.json
    hybridkit gait solve gaits/running.yaml --slope 5 --warm-start gaits/running_slope5_basin10.json \
      --robust 0.05 --robust-controller controllers/dlqr.yaml -o gaits/running_slope5_basin10.json ;;&
  mincot|all)
    # Lowest COT found: seed 2's cold start (COT 0.465; the other cold starts tried, seeds
    # 0-6 and the 12 of seed 20, gave 1.70-5.31 or the default gait's 2.62). The 5 deg gait continues it uphill in 0.5 deg steps (larger
    # steps do not complete a step on the new slope).
    T=$(mktemp -d)
    hybridkit gait solve gaits/running.yaml --starts 1 --seed 2 -o gaits/running_level_mincot.json
    prev=gaits/running_level_mincot.json
    for s in 0.5 1 1.5 2 2.5 3 3.5 4 4.5; do
      hybridkit gait solve gaits/running.yaml --slope $s --warm-start $prev --max-iter 1000 \
        -o $T/slope_$s.json
      prev=$T/slope_$s.json
    done
    hybridkit gait solve gaits/running.yaml --slope 5 --warm-start $prev --max-iter 1000 \
      -o gaits/running_slope5_mincot.json
    rm -r "$T" ;;&
  default|all)
    # The default gaits of `run` and `table3` (issue 4): the lowest-COT gaits found that pole
    # placement (controllers/pole_placement.yaml, poles in [0, 0.2]) brings back from
    # x* (1 +- 5 %) on the full model. From the minimum-COT gaits (which fall from +5 % at
    # the first touchdown, level, and from -5 %, 5 deg), a lift-off of at least 15 m/s^2
    # and robust rounds at +-5 %, accepted by the full-model check. (Level: 20 m/s^2 gives
    # COT 0.4747; at 5 deg the bound is not active.)
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_mincot.json \
      --lift-acceleration 15 --robust 0.05 --robust-rounds 3 --max-iter 1000 \
      -o gaits/running_level.json
    hybridkit gait solve gaits/running.yaml --slope 5 --warm-start gaits/running_slope5_mincot.json \
      --lift-acceleration 15 --robust 0.05 --robust-rounds 3 --max-iter 1000 \
      -o gaits/running_slope5.json ;;&
  pp|all)
    # The constant-torque gait that pole placement with python-control's eigenvectors
    # (controllers/pole_placement_robust.yaml) brings back from the largest start found
    # (+-2 %, 7-8 steps; COT 3.69; made with that rule, before the least-effort one): a
    # stance of at least 0.052 s (the basin10 gait lasts 0.040 s, and those corrections from
    # 5 % reach 1624 N m; here 118), then a 0.1 m clearance margin and a 150 m/s^2 lift-off,
    # then robust rounds at +-2 %.
    # About 13 minutes on one core (the robust rounds 11-13).
    T=$(mktemp -d)
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_basin10.json \
      --min-duration stance=0.052 --max-iter 1000 -o $T/stance.json
    hybridkit gait solve gaits/running.yaml --warm-start $T/stance.json $PP -o $T/clear.json
    hybridkit gait solve gaits/running.yaml --warm-start $T/clear.json $PP --robust 0.02 \
      --robust-rounds 3 --robust-controller controllers/pole_placement_robust.yaml \
      -o gaits/running_level_pp.json
    rm -r "$T" ;;&
  pp-slope5|all)
    # Its 5 deg counterpart: the level gait continued uphill in 0.5 deg steps under the same
    # constraints (pole placement brings it back from +-1 %; robust rounds at +-2 % on the
    # slope ended rejected, +2 % diverging).
    T=$(mktemp -d)
    prev=gaits/running_level_pp.json
    for s in 0.5 1 1.5 2 2.5 3 3.5 4 4.5; do
      hybridkit gait solve gaits/running.yaml --slope $s --warm-start $prev $PP -o $T/slope_$s.json
      prev=$T/slope_$s.json
    done
    hybridkit gait solve gaits/running.yaml --slope 5 --warm-start $prev $PP \
      -o gaits/running_slope5_pp.json
    rm -r "$T" ;;&
  var|all)
    # Piecewise-constant torques (paper 3.3): 4 + 4 intervals of 0.02 / 0.04 s, 8 + 8 of
    # 0.01 / 0.02 s. Minimum COT by continuation from the constant-torque basin10 gait ...
    V4="--stance-intervals 4 --stance-dt 0.02 --flight-intervals 4 --flight-dt 0.04"
    V8="--stance-intervals 8 --stance-dt 0.01 --flight-intervals 8 --flight-dt 0.02"
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_basin10.json $V4 \
      --max-iter 2000 -o gaits/running_level_var4_mincot.json
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_var4_mincot.json $V8 \
      --max-iter 2000 -o gaits/running_level_var8_mincot.json
    # ... and the defaults of run/table3 on these intervals, which pole placement (poles in
    # [0, 0.2]) brings back from x* (1 +- 5 %): a 6 cm clearance margin keeps the swing foot
    # clear in stance, then the old stance foot must leave the ground at >= 20 m/s^2 (the
    # minimum-COT gaits start flight at -11 m/s^2 and scuff it under any correction).
    # The shipped var4 / var8 defaults are this chain's results at commit d8a5805. The chain
    # runs 700-2000 IPOPT iterations per stage and is sensitive to the last digits of its
    # start: re-run after a 1e-9 change of running_level_basin10.json it ended at a var4 gait
    # of COT 0.194 with max |eig| 445, and a re-solve of the shipped gait from itself moves it off
    # its torque-switch margin to COT 0.294, which pole placement no longer brings back from
    # +5 %. So `var` does not overwrite them unless asked: `bash gaits/make_gaits.sh var-chain`.
    ;;&
  var-chain)
    V4="--stance-intervals 4 --stance-dt 0.02 --flight-intervals 4 --flight-dt 0.04"
    V8="--stance-intervals 8 --stance-dt 0.01 --flight-intervals 8 --flight-dt 0.02"
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_var4_mincot.json $V4 \
      --clearance 0.06 --max-iter 2000 -o gaits/running_level_var4.json
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_var4.json $V8 \
      --clearance 0.06 --max-iter 2000 -o gaits/running_level_var8.json
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_var4.json $V4 \
      --clearance 0.06 --lift-acceleration 20 --max-iter 2000 -o gaits/running_level_var4.json
    hybridkit gait solve gaits/running.yaml --warm-start gaits/running_level_var8.json $V8 \
      --clearance 0.06 --lift-acceleration 20 --max-iter 2000 -o gaits/running_level_var8.json ;;&
  metrics)
    # Recompute the metrics of every shipped gait with this version (x, u kept; recorded in
    # provenance.metrics_updated): run after a metric's definition changes.
    for g in gaits/*.json; do hybridkit gait check "$g" --update > /dev/null; done ;;&
  friction|all)
    # The basin10 gait with the stance foot's friction ratio (DESIGN.md 2) bounded by 1.0,
    # by continuation in the bound from its own 1.20.
    prev=gaits/running_level_basin10.json
    for mu in 1.15 1.1 1.05; do
      hybridkit gait solve gaits/running.yaml --friction $mu --warm-start $prev --max-iter 1000 \
        -o gaits/running_level_friction1.json
      prev=gaits/running_level_friction1.json
    done
    hybridkit gait solve gaits/running.yaml --friction 1.0 --warm-start $prev --max-iter 1000 \
      -o gaits/running_level_friction1.json ;;&
  table3|all)
    # The gait of Table 3 (issue 18): the default gait continued to lower torques, then to the
    # swing-foot margins. At the URDF's 500 N m the gaits sit on the motor limits and the map
    # is strongly curved in u (a 50 N m correction leaves a 20 % error against B du on the
    # basin10 gait); with every torque within 200 N m, `place` asks 57 N m from 5 % and the
    # paper's controllers settle from 5 % in 5-10 steps. 450 -> 200 N m, then clearance 0.03,
    # 0.04 (0.05 infeasible) and the swing foot 0.05 m up in stance (0.054 infeasible; 195 N m
    # infeasible from here). Its Table 3 scores 37 of 60 (docs/results/table3.md).
    T=$(mktemp -d)
    prev=gaits/running_level.json
    for torque in 450 400 350 300 250 200; do
      hybridkit gait solve gaits/running.yaml --warm-start $prev --max-torque $torque \
        -o $T/torque_$torque.json
      prev=$T/torque_$torque.json
    done
    for clearance in 0.03 0.04; do
      hybridkit gait solve gaits/running.yaml --warm-start $prev --max-torque 200 \
        --clearance $clearance -o $T/clearance_$clearance.json
      prev=$T/clearance_$clearance.json
    done
    hybridkit gait solve gaits/running.yaml --warm-start $prev --max-torque 200 \
      --clearance 0.04 --clearance-of stance:foot_2=0.05 -o gaits/running_level_table3.json
    rm -r "$T" ;;&
  table3-10pct|all)
    # The Table 3 gait with a +-10 % basin (issue 18): from x* (1.10) the paper's controllers
    # made the leading foot touch down early in the flight (0.06 s of 0.19 s) on the Table 3
    # gait. Its flight motors may now reach 300 N m (the stance motors stay within 200) and
    # the landing foot is held 5, 6, then 7 cm up in flight (8 cm: infeasible from 7). `place`,
    # state feedback at r = 0.3 and linear OGY at r = 0.2 settle from +-10 %; its Table 3
    # scores 24 of 60 (docs/results/table3_10pct.md): ours settle where the paper's diverge.
    T=$(mktemp -d)
    prev=gaits/running_level_table3.json
    FLIGHT300="--max-torque-of flight:hip_motor=300 --max-torque-of flight:knee_1_motor=300
      --max-torque-of flight:knee_2_motor=300"
    for landing in 0.05 0.06 0.07; do
      out=$T/landing_$landing.json
      [ "$landing" = 0.07 ] && out=gaits/running_level_table3_10pct.json
      # shellcheck disable=SC2086
      hybridkit gait solve gaits/running.yaml --warm-start $prev --max-torque 200 $FLIGHT300 \
        --clearance 0.04 --clearance-of stance:foot_2=0.05 --clearance-of flight:foot_2=$landing \
        --max-iter 1000 -o $out
      prev=$out
    done
    rm -r "$T" ;;&
  compass|all)
    # The passive compass-gait walker at 0.0525 rad downhill: no controls, no objective.
    hybridkit gait solve gaits/compass_gait.yaml --slope -3.008 -o gaits/compass_gait.json ;;&
  hopper|all)
    # The spring-mass hopper (docs/robots.md): a cold start at 2 m/s (seed 0's first start;
    # stance and flight of at least 0.08 s keep IPOPT away from the degenerate hops of a few
    # ms it otherwise ends at), then re-solved with a landing normal impulse of >= 3 N s (the
    # cold gait lands on the default bound, 1 N s, i.e. the 1 kg foot at 1 m/s, and from -5 %
    # rates the closed loop then tips the body over in the second flight), then continued to
    # 3 and 4 m/s.
    T=$(mktemp -d)
    H="--min-duration stance=0.08 --min-duration flight=0.08"
    hybridkit gait solve gaits/hopper.yaml --speed 2 $H --starts 1 --seed 0 -o $T/hopper_2ms_cold.json
    H="$H --touchdown-impulse 3"
    hybridkit gait solve gaits/hopper.yaml --speed 2 --warm-start $T/hopper_2ms_cold.json $H \
      -o gaits/hopper_2ms.json
    hybridkit gait solve gaits/hopper.yaml --speed 3 --warm-start gaits/hopper_2ms.json $H -o $T/hopper_3ms.json
    hybridkit gait solve gaits/hopper.yaml --speed 4 --warm-start $T/hopper_3ms.json $H \
      -o gaits/hopper_4ms.json
    rm -r "$T" ;;&
  walker|all)
    # McGeer's kneed passive walker at 0.0504 rad downhill (the graph's slope and its
    # 0.05 N s least touchdown impulse): no controls, one start followed until it settles.
    hybridkit gait solve gaits/kneed_walker.yaml --starts 1 -o gaits/kneed_walker.json ;;&
  five-link|all)
    # The five-link walker (RABBIT's parameters) at 0.7 m/s under the problem its graph
    # declares (torso within +-0.2 rad, knees 0.05 rad from their stops, a step of at least
    # 0.3 m in 0.35-0.45 s), cold: a guess from a posture, then one solve holding the swing
    # foot 2 cm clear (about 70 s; benchmarks/bench_walker_solve.py times it).
    T=$(mktemp -d)
    hybridkit gait guess gaits/five_link_walker.yaml --posture torso=0.05 --posture knee_1=-0.3 \
      --posture knee_2=-0.5 --step-length 0.3 --step-duration 0.45 -o $T/guess.json
    hybridkit gait solve gaits/five_link_walker.yaml --warm-start $T/guess.json \
      --clearance-of stance:foot_2=0.02 -o gaits/five_link_walker.json
    rm -r "$T" ;;&
  five-link-hzd|all)
    # The five-link walker under virtual constraints fitted to the gait above
    # (gaits/five_link_walker_hzd.yaml): Newton's method on the map with the law in the loop,
    # from that gait's section state with zero constant torques, after 60 steps of the map
    # (about 30 s); run after five-link.
    hybridkit gait solve gaits/five_link_walker_hzd.yaml --newton \
      --warm-start gaits/five_link_walker.json --warm-start-state-only \
      -o gaits/five_link_walker_hzd.json ;;&
  five-link-hzd-mincot|all)
    # The same graph's gait designed by the NLP with the law in the loop (issue 30 item 3):
    # its 8 controls (4 constant torques added to the law's, 4 offsets of the swing leg's last
    # Bezier coefficients) minimise the COT under the open-loop walker's gait problem, from the
    # law's own orbit above (about 100 s); run after five-link-hzd.
    hybridkit gait solve gaits/five_link_walker_hzd.yaml --warm-start gaits/five_link_walker_hzd.json \
      --joint-bound stance:torso=-0.2,0.2 --stop-margin 0.05 --min-step-length 0.3 \
      --clearance-of stance:foot_2=0.02 -o gaits/five_link_walker_hzd_mincot.json ;;&
  swing-pd|all)
    # The Table 3 gait's orbit under gaits/running_swing_pd.yaml (a stance law toward the
    # gait's own step: the NLP is the law-free one, so this is the Table 3 gait, x* within
    # 3e-11), re-solved from it under its own constraints; run after table3.
    hybridkit gait solve gaits/running_swing_pd.yaml --warm-start gaits/running_level_table3.json \
      --max-torque 200 --clearance 0.04 --clearance-of stance:foot_2=0.05 \
      -o gaits/running_level_swing_pd.json ;;&
  swing-bezier|all)
    # The law's own orbit under gaits/running_swing_bezier.yaml (swing-leg servos toward
    # Bezier references fitted to the Table 3 gait's stance, their last coefficients as
    # controls): Newton's method on the map from the Table 3 gait, its torques kept and the
    # references at the graph's values (about 10 s); run after table3.
    hybridkit gait solve gaits/running_swing_bezier.yaml --newton \
      --warm-start gaits/running_level_table3.json -o gaits/running_level_swing_bezier.json ;;
esac
