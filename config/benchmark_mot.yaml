# benchmark_mot -- configuration of the offline real-data benchmark (rosrun map_tracking benchmark_mot).
# Not a node: read once by the command (--config). Relative paths: calibration paths are relative to the data
# folder (--data, $MAP_TRACKING_DATA or ../shared/data), weights relative to the package root.
#
# How the values were chosen (data README split): NOTHING here was chosen by looking at a PETS09-S2L1,
# TUD-Stadtmitte or Wildtrack score. The tracker parameters and the score thresholds come from
# `rosrun map_tracking benchmark_mot tune` on the TRAIN sequences (TUD-Campus and KITTI-17 with SORT's Faster
# R-CNN detections, MOT16-09-half with its public DPM detections at score >= 0.3), which have no camera model:
# each gets a level-camera ground homography from its own gt boxes (horizon row and camera height from box
# height vs foot row, a 1.7 m person, focal = image height, 721.5 px for KITTI), the detections go through it
# exactly as here, and the tracks are scored in world coordinates at 1 m -- the benchmark's own metric --
# against the gt boxes' foot points mapped through the same model (`tune --objective world`, the default since
# Dec 13 03:20 UTC; before, the 2D IoU metrics: `--objective iou`); objective = mean (MOTA + IDF1) / 2 over the
# sequences; coordinate descent over the candidate values in src/map_tracking/benchmark/tune.py (2 passes, a
# move needs a gain > 0.003, else the default stays).
# Why the objective changed (disclosed: the motivation came from a held-out result): with the 2D objective the
# 2 s interpolation made TUD-Stadtmitte worse in the world metrics while better in 2D -- a low camera turns a
# few pixels at the feet into metres, which a 2D objective cannot see. The world objective, the offline RTS
# smoother and the longer interpolation / stitching candidates were all fixed before the re-tune, and its
# result was taken as it came, before any held-out run.
# The embedder is a tuned choice too (Dec 17): the same two-start tune with each embedder, the better train
# objective kept -- histogram 0.783 against the CNN's 0.740 (see Appearance). Disclosed: the histogram tune was
# run because the robot's default embedder is the histogram (config/detector.yaml), a choice made from the
# held-out re-ID scores of issue 6; the choice between the two was made by the train objective, before any
# held-out tracking run with the histogram.
# Since Dec 17 the descent also scores three synthetic elevated-camera train sequences (benchmark.synthetic: the
# real train trajectories of ETH seq_eth and UCY zara01/02 seen by a reasoned camera 6 m up at 7.5 fps, with a
# detection noise measured on the train detections; counted as one set; `tune --no-synthetic` leaves them out).
# Re-tuned with them (`tune --from-config --embedder E`, two starts each; protocol committed first, 170d599):
# histogram 0.759 (real sets 0.783, synthetic 0.687; no move from these values), fused 0.756, cnn 0.756 (both
# with accel 0.5, n_init_time 0.2, cosine 0.2; synthetic 0.729) -> the histogram and the values below stay.
# Since Dec 17 (56ba02b) the synthetic sets borrow real train appearance (benchmark.synthetic.appearance_bank):
# re-tuned (protocol 3, with the height-gate candidates below): histogram 0.776 (real 0.783, synthetic 0.755; no
# move), cnn 0.775 (real 0.772, synthetic 0.785), fused 0.771 (real 0.766, synthetic 0.789) -> the histogram and the values below stay.
# Since Dec 17 (6f1bd6f, protocol 4) the tracker can use appearance in its second stage too (a cosine veto, an
# appearance cost; tracker.h step 5), both tune candidates: re-tuned, each embedder two starts -- cnn 0.786 (real
# 0.773, synthetic 0.828), histogram 0.782 (real 0.783, synthetic 0.779; from its values it only took the veto
# 0.4), fused 0.782 (real 0.765, synthetic 0.831) -> the CNN and its values below (the best train objective is kept,
# as the protocol says; its lead over the histogram, 0.004, is above the descent's 0.003 margin).
# Protocol 5 (Dec 17, committed before its tunes): the synthetic sets' detection noise gains two failure modes
# measured on the train detections (benchmark.synthetic): recall by the hidden fraction (0.82 / 0.77 / 0.65 /
# 0.19 for [0, .25) / [.25, .5) / [.5, .75) / [.75, 1], instead of 0.81 up to half hidden and none beyond) and
# false positives on part of a person (0.089 per person and frame, placed as the measured ones are: 10 % of them
# cut more than half a box height above the feet; they borrow their person's appearance) beside background
# clutter (0.046 per frame). The cnn and histogram embedders each get the two-start tune (`tune --from-config
# --embedder E`: from the defaults and from its protocol-4 end point), same grid as protocol 4; the best train
# objective is kept; the held-out benchmark is run once and reported as it comes. (The fused embedder, never
# ahead on train, is left out for time.) Before its tune, at the values below: 0.799 (real 0.773, synthetic
# 0.880; the old noise model: 0.786, synthetic 0.828). Result (1366 s / 1331 s, two at a time): cnn 0.799 (real
# 0.773, synthetic 0.880; no move from its values; from the defaults 0.773, ending with the height gate
# [1.2, 2.3], veto 0.4, n_init 5), histogram 0.798 (real 0.783, synthetic 0.844; no move from its protocol-4
# values; from the defaults 0.768) -> the CNN and every value below stay; the held-out figures stay with them.
# Protocol 6 (Dec 17, committed before its tune): the "ours online" rows -- what a live consumer of the tracker
# node gets, no offline step -- ran with the values tuned for the offline rows. They get their own tune:
# `tune --online --from-config` (tune.tune_online; the configured embedder and SORT-detection threshold; every
# candidate run as online_config runs it; grid: the tracker keys and coast_output 0 / 0.25 / 0.5 / 1 / 2 s -- the
# node publishes a confirmed track while it coasts, with its time since update, so how long to keep showing it
# is the consumer's choice; two starts, the defaults and the offline values; the better end is kept). Its values
# go into the `online` section below, and the held-out benchmark is run once and reported as it comes.
# Protocol 7 (Dec 17, committed before its tunes): most misses that the offline rows leave inside a person's
# track on train (MOT16-09-half, the synthetic sets) lie between two different tracks of that person, often
# because one track went on with someone else. A new offline step cuts a track where its appearance changes
# (mot_benchmark.cleave; run keys cleave_max_cosine 0 = off / 0.2 / 0.3 / 0.4 / 0.5 / 0.6 and cleave_window
# 3 / 5 / 8 detections), before stitching. Train probe at the values below before the commit: 0.5 -> 0.802,
# 0.4 -> 0.803 (window 5) against 0.799. The cnn and histogram embedders each get the two-start tune from their
# protocol-5 end points; the best train objective is kept; the held-out benchmark is run once if the
# configuration changes, and reported as it comes. Result (1133 s / 1106 s, two at a time): cnn 0.807 (real
# 0.785, synthetic 0.873; from its values it took the cleave at 0.4 and interpolation over 4 s; from the defaults
# 0.773, no cleave), histogram 0.805 (real 0.786, synthetic 0.862; the cleave at 0.4 and an appearance cost of
# 0.5 m) -> the CNN with the cleave (cleave_max_cosine 0.4, cleave_window 5) and interpolate_max_gap 4.
# Protocol 8 (Dec 17, committed before its tunes): measured on the train detections (SORT's on TUD-Campus and
# KITTI-17 at 0.7, over the lag nearest 1/7.5 s -- synthetic.measure_detection_noise), a person's misses persist
# (P(miss | missed before) - P(miss | detected before) = 0.63: 0.63 on TUD-Campus at 25 fps, 0.62 on KITTI-17 at
# 10 fps) and so do its box errors (correlation x 0.40, foot 0.44, log height 0.48), while the synthetic train
# sequences drew both independently per frame (re-measured on them: 0.15 and 0.03 / 0.00 / 0.00; `benchmark_mot
# noise` prints all of these). They now draw them as a two-state
# Markov chain and AR(1) processes per person (DetectionNoise.miss_persistence, error_correlation; re-measured on
# them 0.58 and 0.35 / 0.41 / 0.44; misses longer than 1 s: 8 % of miss runs, as on MOT16-09-half's DPM
# detections, against 1 % before). At the protocol-7 values the train objective becomes 0.804 (real 0.785,
# synthetic 0.864; it was 0.807, synthetic 0.873). Plan: the cnn (from these values) and the histogram (from its
# protocol-7 end point) each get the two-start tune; the best train objective is kept; then `tune --online
# --from-config` with that embedder for the online section; the held-out benchmark is run once if the
# configuration changes, and reported as it comes. Result (1070 s / 1049 s, two at a time): cnn 0.804 (real 0.785,
# synthetic 0.864; no move from its values; from the defaults 0.784, synthetic 0.891), histogram 0.800 (real
# 0.787, synthetic 0.839; it took the height gate [1.2, 2.3] m) -> the CNN configuration stays; the online tune
# changed the online section (below).
# Protocol 9 (Dec 18, committed before its tunes): a train-only diagnosis of the synthetic sets' largest loss,
# false positives next to a person (720 of their 771 at the values below; 586 of those go without
# interpolation; re-measured on Dec 20 by `tune --score-only --breakdown`: 734 of 778, 593). One person's track A is stitched across a gap to a later piece B, while a second track C of
# the same person -- started by a duplicate box a moment before A ended -- covers the gap: C coexists with A
# and with B for a few frames, so stitching, which needs a gap, cannot chain A -> C -> B, and the interpolated
# gap duplicates C. New (mot_benchmark.stitch): a track may also be joined to one that started at most
# stitch_max_overlap s before it ended (and ends after it) when the two are within stitch_overlap_distance m on
# average over their shared frames, keeping the earlier track's row there; candidates 0 (off) / 0.25 / 0.5 / 1
# / 2 / 4 s and 0.5 / 0.75 / 1 / 1.5 / 2 m. Train probe at the values below before the commit: 1 s, 1 m ->
# 0.821 (real 0.798, synthetic 0.892) against 0.804. Probed and not put to a tune: the descent's grid edges
# (interpolation over 6 / 8 s -> 0.804, as at 4 s; stitching distance 4 / 5 m -> 0.804 / 0.804; acceleration
# noise 0.25 -> 0.807, +0.0029, not above the margin) and interpolated rows yielding to another track's row
# within 0.2 / 0.3 / 0.5 / 0.75 m (0.806 / 0.805 / 0.790 / 0.776 against 0.807 with torch on 2 threads). Plan:
# the cnn (from these values) and the histogram (from its protocol-8 end point) each get the two-start tune;
# the best train objective is kept; the online rows do not stitch, so the online section stays; the held-out
# benchmark is run once if the configuration changes, and reported as it comes. Result (2063 s / 2068 s, two at
# a time): cnn 0.821 (real 0.798, synthetic 0.892; from its values it took stitch_max_overlap 1 s at 1 m and
# nothing else; from the defaults 0.801), histogram 0.800 (real 0.787, synthetic 0.839; no move from its values;
# from the defaults 0.776) -> the CNN with stitch_max_overlap 1.0, stitch_overlap_distance 1.0.
# Protocol 10 (Dec 20, committed before its tune): a train-only loss breakdown at the protocol-9 values (`tune
# --score-only --breakdown`): the synthetic sets' false positives next to a person are still the largest loss (586 rows; 94
# without interpolation); many are a stitched track's interpolated gap beside a short track of the same person
# inside that gap, which the joins could not chain (its velocity over a few rows is noise): with the step below
# at 1 m / 0.5 s they fall to 314 (synthetic FN 831 -> 846, IDs 39 -> 36; real sets unchanged to within 6). New
# (mot_benchmark.absorb, run keys stitch_absorb_distance / stitch_absorb_slack): such a lone track is relabelled
# as the stitched track. Train probes at the values below before the commit: 1 m -> 0.824 (+0.0027, not above
# the margin); 1 m with 0.5 s slack -> 0.826 (real 0.798, synthetic 0.907) against 0.821; 1.5 m 0.824, 2 m
# 0.824, 1.5 m with 0.5 s 0.824. Also probed and not kept: gaps filled by a cubic Hermite curve through the end
# velocities instead of a straight line (0.814 / 0.815 with the velocity over 1 / 3 rows against 0.821). Plan:
# the cnn alone gets the two-start tune (from these values and from the defaults; the histogram, behind since
# protocol 4, is left out for time, as the fused embedder was in protocol 5); the best end is kept; the online
# rows do not stitch; the held-out benchmark is run once if the configuration changes, and reported as it comes.
# Result (1531 s): no move -- from these values 0.821 (the descent varies one key at a time: the distance alone,
# 1 m at no slack, gains 0.0027, under the 0.003 margin, and the slack alone does nothing with the step off);
# from the defaults 0.801 (unchanged from protocol 9's). So the configuration, and the held-out figures, stay.
# Protocol 11 (Dec 20, committed before its tune): protocol 10's result shows a limit of the search, not of
# the step: the descent varies one key at a time, and a step switched off by one key (0 / None) whose gain
# needs a partner value other than the current one cannot be turned on. The descent now also moves, after each
# pass over the single keys, every pair of tune.COUPLED_KEYS jointly over all pairs of their candidates (same
# 0.003 margin): each off-switch with the key that acts only while it is on -- stitch gap x distance, overlap
# x overlap distance, absorb distance x slack, cleave cosine x window, height range x short boxes (declared by
# that structure, not by their train gains). Grid and margin otherwise unchanged. Plan: the cnn alone gets the
# two-start tune, the two starts run side by side as two processes (`tune --from-config --no-defaults-start`
# and `tune`, from the defaults); the better end is kept; the histogram is left out for time (behind since
# protocol 4); the online rows have no coupled keys; the held-out benchmark is run once if the configuration
# changes, and reported as it comes. Result (1718 s / 1534 s, side by side): from these values 0.825 (real
# 0.798, synthetic 0.905; motion only 0.704) -- its one move, in the first pass, the joint absorb distance 1 m
# with 0.25 s slack (the single keys: nothing); from the defaults 0.801 (real 0.765, synthetic 0.909) -> the
# absorption on at 1 m, 0.25 s; every other value stays. Probed on train and not kept (no tune): a box's position
# fused from its foot and its head lift (0.808 / 0.822 against 0.821 before protocol 11); joining chains across
# 4-30 / 4-60 s gaps by appearance alone where the walk is feasible (0.817-0.820 against 0.825; 0.823-0.825
# within 1-1.5 m of where the other ended); a cleave only
# where another detection is within 1 / 1.5 / 2 / 3 m of the track around the cut (0.822 / 0.825 / 0.825 /
# 0.825: from 1.5 m on every cut already has such a neighbour); stitching's joins by an optimal assignment
# instead of closest pairs first (0.825, no change).
# Protocol 11, amendment (Dec 20, committed before its run, after the CNN's result): time allowed the histogram's
# tune too -- the same descent with `--embedder histogram`, from these values and from the defaults, side by
# side; the best train objective of all ends is kept (the CNN's 0.825 included); if that changes the
# configuration, the held-out benchmark is run once and reported as it comes. Result (1706 s / 1565 s): the
# histogram from these values 0.771 (real 0.740, synthetic 0.861), from the defaults 0.776 (real 0.744,
# synthetic 0.873; it took the absorption at 0.5 m with 1 s slack jointly) -> the CNN's 0.825 stays: no change.
# Protocol 12 (Dec 20, committed before its tune): a train-only diagnosis at the protocol-11 values, each
# detection given its person by the detection ceiling's assignment at 1 m (`tune --score-only --breakdown`,
# oracle.identity_breakdown): the tracks seldom change person (20 switches that last 3+ detections on the real
# sets, 27 on the synthetic ones), but 209 / 936 of a person's detections feed an output track other than the
# person's main one. The largest group (15 of the 43 pairs of one person's tracks on the synthetic sets, in a
# side script) is a short track that lives within a longer track of the same person, near it and with the
# same appearance: a duplicate, output beside the first as a false positive (FP: MOT16-09-half 119, zara02 144).
# New (mot_benchmark.dedup, run keys dedup_distance 0 = off / 0.5 / 0.75 / 1 / 1.5 / 2 m, dedup_slack 0 / 0.25
# / 0.5 / 1 / 2 s, dedup_max_cosine 0.05 / 0.1 / 0.15 / 0.2 / 0.3; after stitching, with appearance only): such
# a track is relabelled as the longer one, whose rows are kept where both have one. Coupled (tune.COUPLED_KEYS):
# the distance with the slack, the distance with the cosine. Train probes at the values below before the
# commit: 1 m, 0.5 s, 0.1 -> 0.832 (real 0.805, synthetic 0.911; MOT16-09-half FP 119 -> 50, zara02 144 -> 85,
# FN unchanged to within 1) against 0.825; 1 m at 0.15 -> 0.823 (KITTI-17 loses 33 true rows to a neighbour);
# without the appearance test 0.5 / 1 m -> 0.812 / 0.772. Also probed and not kept: two tracks' tails
# exchanged after an encounter (within 0.75 / 1 / 1.5 m) when their embeddings before and after it say so by
# more than 0 / 0.1 / 0.2 (0.824-0.826 against 0.825: few swaps to undo, as the diagnosis says). Plan: the cnn
# gets the two-start tune side by side (`tune --from-config --no-defaults-start` and `tune`); the better end
# is kept; the histogram is left out for time (behind by 0.05 since protocol 4); the online rows have no
# offline step; the held-out benchmark is run once if the configuration changes, and reported as it comes.
# Result (2234 s / 2048 s, side by side): from these values 0.825 -> 0.831 (real 0.805, synthetic 0.910; motion
# only 0.704), its one move, in the first pass, dedup_distance 0.5 m (at slack 0.5 s, cosine 0.1; 1 m scores
# 0.0002 more, under the margin); from the defaults 0.814 (real 0.786, synthetic 0.896; it took the dedup at
# 2 m with 2 s slack jointly) -> the dedup on at 0.5 m, 0.5 s, 0.1; every other value stays. Probed after it
# and not kept (no tune): tentative tracks that ended unconfirmed taking part in stitching, output only where
# joined (0.834 at exactly 3 rows, +0.003, at the margin; 0.718 / 0.820 at 1 / 2 rows).
# Protocol 13 (Dec 20, committed before its tunes): at the protocol-12 values the online rows lose most to false
# positives next to a person on train (`tune --score-only --online --breakdown`: 153 real, 655 synthetic) and to
# a person's detections off its main track (332 / 1614): second tracks on one person, which the online rows
# cannot deduplicate afterwards. New in the tracker (tracker.h rule 7; TrackerConfig.same_source_duplicate_distance,
# m, 0 = off, the default): an unmatched detection does not start a track when a confirmed track that the same
# batch updated lies within that distance and, both with appearance, within max_cosine_distance of its gallery
# (a second box on a person already tracked). Tune candidates 0 / 0.5 / 0.75 / 1 / 1.5 m (TRACKER_GRID, so the
# online and the offline tunes both search it). Train probes before the commit (one key at a time): online
# 0.703 -> 0.706 / 0.707 / 0.708 / 0.708 at 0.5 / 0.75 / 1 / 1.5 m (synthetic 0.780 -> 0.799 at 1 m; real
# unchanged); offline 0.831 -> 0.832 / 0.834 / 0.832 / 0.831 (0.75 m: +0.0028, under the margin). Plan: `tune
# --online --from-config` (two starts) for the online section, and the offline two-start tune side by side
# (`tune --from-config --no-defaults-start` and `tune`); the better end of each is kept; the held-out benchmark
# is run once if the configuration changes, and reported as it comes. Result: the online tune (210 s, below) took
# same_source_duplicate_distance 0.5 m from either start (0.703 -> 0.706); the offline tune (2618 s / 2193 s,
# side by side with it) did not move from these values (0.831; the rule's best single move, 0.75 m, +0.0028
# is under the margin), from the defaults 0.812 -> the offline values stay, the online section takes the rule.
# Protocol 14 (Dec 20, committed before its tune): at the protocol-13 values the train FP with nobody within 1 m
# (`tune --score-only --breakdown`: 156 real, 42 synthetic) include tracks confirmed on a false detection that
# repeats for a few frames, and the FP next to a person (35 / 261) short second tracks that no later step
# joined; confirmation judges only a track's first frames, offline the whole life is known. New
# (mot_benchmark.drop_short_tracks, run key min_track_detections 0 = off / 4 / 6 / 8 / 10 / 15 / 20): after
# stitching and deduplication, an output track fed by fewer detections is dropped. It counts detections, not
# seconds: a probe by time (tracks shorter than 1 s dropped) lost TUD-Campus's people, whose sequence lasts
# 2.8 s (real 0.805 -> 0.790). Train probes before the commit (the key alone, against 0.8314): 0.8319 / 0.8335 /
# 0.8343 / 0.8345 / 0.8343 / 0.8355 / 0.8317 / 0.8310 at 5 / 6 / 7 / 8 / 9 / 10 / 15 / 20 detections (real
# 0.805 -> 0.810 at 10: KITTI-17 FP 41 -> 35, MOT16-09-half 50 -> 36; synthetic 0.910 -> 0.911).
# Also probed and not kept: each track's ends extrapolated at constant velocity for 0.15 / 0.3 / 0.5 s
# (0.824 / 0.807 / 0.788 at 10 detections against 0.836: people leave the image where their tracks end); a
# mean-detection-score floor per track (0.75-0.9: 0.784-0.808; the train sets' score scales differ); longer
# interpolation (6 / 8 s: no change; with 8 s stitching 0.829-0.831). Plan: the cnn gets the two-start tune side
# by side (`tune --from-config --no-defaults-start` and `tune`); the better end is kept; the online rows cannot
# know a track's length (the key is off there); the held-out benchmark is run once if the configuration
# changes, and reported as it comes. Result (2795 s / 2491 s, side by side): from these values 0.831 -> 0.839
# (MOTA 0.805, IDF1 0.872; real 0.812, synthetic 0.917; motion only 0.698) with two moves, in the first pass,
# min_track_detections 10 (0.836), then the tracker's same_source_duplicate_distance 1 m (0.839); from the
# defaults 0.812 (real 0.792, synthetic 0.874) -> both moves taken; every other value stays.
# Protocol 15 (Dec 20, committed before its tune): at the protocol-14 values the real train sets' false positives
# with nobody within 1 m (126) come with about as many misses of a person whose detection fed an output track
# (`FN det other` 159): the output row is more than 1 m from a person its detection was near. The offline rows'
# positions come from the RTS smoother, whose process noise was the tracker's accel_noise_xy -- a value the
# tracker's gates need (how far a turning person may go before a miss), not the output. New: run key
# smooth_accel_noise (m/s^2; null = the tracker's; candidates null / 0.1 / 0.15 / 0.25 / 0.5 / 1). Train probes
# before the commit (the key alone, against 0.839 at the tracker's 0.5): 0.832 / 0.839 / 0.846 / 0.843 / 0.840 /
# 0.837 / 0.818 / 0.812 at 0.05 / 0.1 / 0.15 / 0.25 / 0.35 / 1 / 2 / 4. The gain is almost all KITTI-17's (MOTA
# 0.741 -> 0.779, IDF1 0.854 -> 0.880 at 0.15; FP 30 -> 17, FN 146 -> 133), and its curve is not smooth (0.728
# at 0.1); MOT16-09-half, TUD-Campus and the synthetic sets move by less than 0.004: a small set's response,
# disclosed as such. Plan: the cnn gets the two-start tune side by side (`tune --from-config
# --no-defaults-start` and `tune`); the better end is kept; the online rows are not smoothed; the held-out
# benchmark is run once if the configuration changes, and reported as it comes. Result (3266 s / 2940 s, side by
# side): from these values 0.839 -> 0.846 (MOTA 0.813, IDF1 0.878; real 0.822, synthetic 0.918; motion only
# 0.693) with one move, smooth_accel_noise 0.15; from the defaults 0.812 (it left the key at null) -> 0.15.
# The values marked "reasoned" were set from the geometry, not searched.

# ---- Sequences: the camera model of each -------------------------------------------------------------------
# ground: a Tsai calibration xml (PETS 2009), a homography file (.yaml/.json written by
#   `benchmark_mot fit-homography`), or fit_gt: fit the image -> ground homography from the ground truth's foot
#   points (bottom centre of each box) and world columns (TUD-Stadtmitte has no calibration; issue 7 asks for
#   this; it is camera calibration, not tracker tuning), RANSAC at ransac_threshold metres.
# tracking_area (optional): [x_min, x_max, y_min, y_max] in metres, world frame. The tables then also score
#   every row with the ground truth and the tracks both cut to it (mot_benchmark.in_area), besides the full
#   table. PETS09-S2L1: the tracking area of Milan, Andriyenko et al.'s PETS 2009 3D evaluations, as their public
#   MATLAB code sets it (sceneInfo.trackingArea = [-14069.6, 4981.3, -14274.0, 1733.5] mm in View_001's world
#   frame, which is the MOT15 3D frame of gt.txt), cut as their cutGTToTrackingArea / cutStateToTrackingArea
#   cut. Taken as published: no choice here depends on it, and the issue's figures are the full table's (every
#   gt row). Disclosed: added on Dec 20 after a held-out diagnosis (a person walking far behind the annotated
#   area, not in the ground truth, makes 86 of our false positives there), to let the table be compared with
#   that literature; it is not a figure we claim for the issue's aim.
sequences:
  PETS09-S2L1:
    ground: calibration/pets2009/View_001.xml
    tracking_area: [-14.0696, 4.9813, -14.274, 1.7335]
  TUD-Stadtmitte:
    ground: fit_gt
    ransac_threshold: 0.5

# ---- Scoring ------------------------------------------------------------------------------------------------
# max_distance: a track matches a ground-truth person within this distance on the ground (m); 1 m as the
#   3D MOT 2015 benchmark.
max_distance: 1.0
# world_gt: ground-truth rows of the world metrics: all (every row of gt.txt; the figures of issue 7 --
#   SORT on PETS09-S2L1 MOTA 0.717, IDF1 0.378 -- are measured so) or devkit (conf = 0 rows dropped).
#   The 2D IoU metrics always use the devkit filtering.
world_gt: all

# ---- Detections ---------------------------------------------------------------------------------------------
# min_score per detection source: detections below it are dropped before the tracker.
#   public: the sequences' det/det.txt (MOT15 ACF scores, about 0..150). Tuned on TUD-Campus + KITTI-17, world
#     objective, histogram embedder: 0 / 10 / 20 / 30 / 50 -> 0 (objective 0.603 / 0.572 / 0.552 / 0.495 /
#     0.245; with the CNN embedder 10 had won: 0.594 / 0.599 / 0.564 / 0.502 / 0.263; the 2D objective had
#     chosen 20).
#   sort_frcnn: SORT's Faster R-CNN detections (0..1). Tuned on TUD-Campus + KITTI-17, world objective,
#     histogram: 0 / 0.3 / 0.5 / 0.7 / 0.9 -> 0.7 (objective 0.641 / 0.641 / 0.641 / 0.643 / 0.610; the files
#     hold no detection below 0.5). The CNN and the 2D objective had chosen 0.7 too.
#   ours: our CenterNet detector (0..1), `benchmark_mot tune --detector` (world objective, histogram) on
#     TUD-Campus + KITTI-17 with the tracker parameters below and the weights md5 a393b2bc: 0.1 / 0.2 / 0.3 /
#     0.4 / 0.5 / 0.6 -> 0.3 (objective 0.177 / 0.644 / 0.675 / 0.671 / 0.628 / 0.548; with the CNN and its
#     values 0.3 too; the 2D objective with the earlier tracker values had chosen 0.2). Rerun it when the
#     weights change. (The detector was trained on these sequences: optimistic there.)
#   Protocol 4 (CNN, the embedder chosen): public 0 / 10 / 20 / 30 / 50 -> 10 (0.593 / 0.599 / 0.564 / 0.502 /
#     0.262); sort_frcnn 0 / 0.3 / 0.5 / 0.7 / 0.9 -> 0.7 (0.657 / 0.657 / 0.657 / 0.668 / 0.655).
min_score:
  public: 10.0
  sort_frcnn: 0.7
  ours: 0.3

# ---- Appearance ---------------------------------------------------------------------------------------------
# embedder: cnn (models/reid_mot.pt, the re-ID CNN trained on the train sequences), histogram (the colour
#   histogram, the robot's default) or fused (both; cosine distance = the mean of the two). Tuned on train
#   (world objective, each embedder with its own two-start tune): histogram 0.783 (MOTA 0.742, IDF1 0.823)
#   against cnn 0.740 (0.708, 0.772) and fused 0.755 (0.718, 0.792) -> histogram; with the synthetic sets
#   (above) histogram 0.759, fused 0.756, cnn 0.756 -> histogram.
#   Protocol 4 (second-stage appearance): cnn 0.786, histogram 0.782, fused 0.782 -> cnn.
embedder: cnn
reid_weights: models/reid_mot.pt

# ---- Our detector (the "ours + our detector" row; --no-detector skips it) ------------------------------------
detector:
  model: mobilenetv2
  weights: models/centernet_mobilenetv2_person.pth
  input_size: 384          # config/detector.yaml's value for these weights
  score_threshold: 0.05    # decode threshold; min_score.ours filters afterwards

# ---- Ground-plane positions and output (benchmark.mot_benchmark.RunConfig) ----------------------------------
run:
  # Foot-point pixel noise: pixel_sigma + pixel_sigma_rel * box height (px), propagated through the camera
  # model's Jacobian. Reasoned: a box's bottom edge is off by a few pixels, more for big (near) boxes.
  # Checked on train (2D objective, with the tracker values of that time; an ad-hoc sweep, Dec 13): pixel_sigma
  # 1 / 2 / 4 with pixel_sigma_rel 0.02 -> 0.619 / 0.674 / 0.666; pixel_sigma_rel 0 / 0.02 / 0.05 / 0.1 with
  # 2 px -> 0.509 / 0.674 / 0.637 / 0.607: the reasoned values are the best of these.
  pixel_sigma: 2.0
  pixel_sigma_rel: 0.02
  # std of the fixed height z = 0 (m). Reasoned (a 3D tracker needs a finite z variance).
  sigma_z: 0.1
  # Write a track's frames from before its confirmation once it is confirmed (offline). Tuned: true.
  backfill_tentative: true
  # Linear interpolation of gaps up to this many seconds (offline; 0 = off). Tuned (world objective):
  # 0 / 0.5 / 1 / 2 / 3 / 4 -> 3 (last move of the descent from the previous values, 0.735 -> 0.740; from the
  # defaults the descent ended at 2; figures of the CNN tune, the histogram tune kept 3). The 2D tune had 2 as
  # its largest candidate, and chose it.
  # Protocol 7 (CNN): 4.
  interpolate_max_gap: 4.0
  # RTS smoothing (offline): each track's positions re-estimated from all its detections, past and future, by a
  # constant-velocity Rauch-Tung-Striebel smoother with process noise smooth_accel_noise (below; until protocol
  # 15 the tracker's accel_noise_xy) and the detections'
  # covariances (benchmark.mot_benchmark.rts_smooth); interpolation then runs between smoothed positions.
  # Tuned (world objective): false / true -> true (CNN tune: +0.012 from either start; the histogram tune kept
  # it from either start). No effect on the 2D objective
  # (the boxes are the detections').
  smooth: true
  # Protocol 15: the smoother's own process noise (m/s^2); null: the tracker's accel_noise_xy (as before).
  # Candidates above (protocol 15). Tuned (protocol 15, CNN from its values): 0.15 (0.839 -> 0.846).
  smooth_accel_noise: 0.15
  # Output a confirmed track that was missed for at most this many seconds at its predicted position (an
  # online gap filling; 0 = off). This is the offline rows' value; the online rows have their own (`online`). Tuned: 0 / 0.25 / 0.5 / 1 -> 0 (every track end then gives false positives
  # while the track waits for max_age).
  coast_output: 0.0
  # Implied-height gate (mot_benchmark.gate_heights; ground_plane.implied_heights): the height a person standing
  # at a box's foot point must have for the box top to be where it is. Taller than max metres: dropped (a false
  # detection, or a box over two people). Shorter than min: short_boxes -- head: its feet are hidden or cut
  # off, so it is lifted by its top edge at person_height (ground_plane.head_positions), or left as it is
  # where its top ray cannot reach that height (a child, someone sitting); drop: discarded. Boxes
  # cut by the image's top or bottom edge and cameras without 3D are left as they are. null = off.
  # Candidates of the tune: off, [1.0, 2.6], [1.2, 2.3], [1.4, 2.1] (reasoned around adult heights, 1.5-1.95 m,
  # with the box's own error); short_boxes head / drop.
  # Protocols (each committed before its tune; each embedder's two-start tune; what the tune chooses is kept,
  # and the held-out benchmark is run once and reported as it comes): (1) the gate dropping short boxes
  # (409c9c4): off for every embedder (it lost MOT16-09-half's true detections below its level camera's
  # horizon); (2) short boxes lifted by their heads, or left as they are where the top ray cannot reach
  # person_height: neutral on train (0.759 off, 0.760 at [1.2, 2.3]); its tune superseded by (3) the
  # synthetic sets with borrowed appearance (56ba02b): off for the histogram, [1.2, 2.3] for the CNN, whose
  # objective is 0.001 lower -> off.
  height_range: null
  short_boxes: head
  person_height: 1.7          # m, the head lift's height prior (reasoned: adults of both sexes)
  person_height_sigma: 0.1    # m
  # Offline track stitching (benchmark.mot_benchmark.stitch): a track that ends is joined to one that starts
  # at most stitch_max_gap s later when their constant-velocity extrapolations to the middle of the gap are
  # within stitch_max_distance m and their mean embeddings within stitch_max_cosine (cosine distance).
  # Tuned (world objective; gap 0 / 1 / 2 / 4 / 8 s, distance 1 / 1.5 / 2 / 3 m, cosine 0.2 / 0.3 / 0.4 / 0.6 / 2)
  # -> 4 s, 2 m, 0.3 (histogram; the CNN tune: 4 s, 1.5 m, 0.3; the descents from the defaults: 4 s, 1.5 m,
  # 0.3 with the histogram, off with the CNN). The 2D tune had left it off (+0.003 at 4 s, not more than the
  # margin).
  # Protocol 4 (CNN): 4 s, 3 m, 0.3.
  stitch_max_gap: 4.0
  stitch_max_distance: 3.0
  stitch_max_cosine: 0.3
  # Protocol 9: stitching also joins a track to one that started at most stitch_max_overlap s before it ended
  # (0 = off) when the two stay within stitch_overlap_distance m on average over the frames they share (two
  # tracks of one person at a hand-over; the earlier track's row is kept there). Candidates 0 / 0.25 / 0.5 / 1 /
  # 2 / 4 s and 0.5 / 0.75 / 1 / 1.5 / 2 m. Tuned (protocol 9; CNN from its values): 1 s, 1 m (0.804 -> 0.821).
  stitch_max_overlap: 1.0
  stitch_overlap_distance: 1.0
  # Protocol 10: after stitching, a lone track (nothing joined to it) that lies within a gap of a stitched track
  # -- strictly inside, or reaching at most stitch_absorb_slack s beyond the gap's ends -- and stays within
  # stitch_absorb_distance m on average of the straight line across the gap is relabelled as that track
  # (mot_benchmark.absorb; 0 = off). Candidates 0 / 0.5 / 1 / 1.5 / 2 m and 0 / 0.25 / 0.5 / 1 s. Tuned
  # (protocol 10): no move from off (1 m alone +0.0027, under the margin); protocol 11 (the two keys moved
  # jointly): 1 m with 0.25 s (0.821 -> 0.825).
  stitch_absorb_distance: 1.0
  stitch_absorb_slack: 0.25
  # Offline cleaving (benchmark.mot_benchmark.cleave; protocol 7), before stitching: a track is cut where the mean
  # embeddings of its cleave_window detections before and after a point are farther apart than cleave_max_cosine
  # (cosine distance; 0 = off) -- a track that went on with another person; stitching may join each piece to its
  # person's other pieces. Tuned (world objective; 0 / 0.2 / 0.3 / 0.4 / 0.5 / 0.6 and 3 / 5 / 8 detections) ->
  # 0.4 with 5 (CNN and histogram alike, from their values; the descents from the defaults left it off).
  cleave_max_cosine: 0.4
  cleave_window: 5
  # Protocol 12: after stitching, a track whose life lies within a longer track's (give or take dedup_slack s),
  # whose rows stay within dedup_distance m on average of that track's path and whose mean embedding is within
  # dedup_max_cosine of its is a duplicate of it and is relabelled as it (mot_benchmark.dedup; the longer
  # track's rows are kept where both have one; with appearance only; 0 = off). Candidates above (protocol 12).
  # Tuned (protocol 12, CNN from its values): 0.5 m at 0.5 s and 0.1 (0.825 -> 0.831).
  dedup_distance: 0.5
  dedup_slack: 0.5
  dedup_max_cosine: 0.1
  # Protocol 14: after stitching and deduplication, an output track fed by fewer than this many detections is
  # dropped (mot_benchmark.drop_short_tracks; counted under the track's final id; 0 = off). Candidates above
  # (protocol 14). Tuned (protocol 14, CNN from its values): 10 (0.831 -> 0.836 alone; 0.839 with the tracker's
  # same-source rule below).
  min_track_detections: 10

# ---- Tracker (TrackerConfig keywords; meanings in config/tracker.yaml) ---------------------------------------
# Before protocol 4 (below), tuned on train: `benchmark_mot tune --from-config --embedder histogram` (world objective; Dec 17, 149 s).
# Coordinate descent is path dependent, so it runs twice, with the run keys above in the same descent (2 passes
# each): from config/tracker.yaml's defaults it ends at max_age 1, max_euclidean_distance 2 (train objective
# 0.745); from the values of the CNN tune (below, in brackets) at the values below (0.783, kept). The others
# keep config/tracker.yaml's defaults. The default of each tuned key, its candidates, the choice [CNN tune]:
#   n_init                  3    [1, 2, 3, 4, 5, 6]          -> 4    [5]
#   n_init_time (s)         0    [0, 0.1, 0.2, 0.3, 0.5]     -> 0    [0] (no gain > margin: the train sets,
#                                                                    10-30 fps, keep hits)
#   max_age (s)             2.5  [0.5, 1, 2, 3, 5]           -> 1    [2]
#   accel_noise_xy (m/s^2)  1.5  [0.5, 1, 1.5, 3]            -> 1    [0.5]
#   max_cosine_distance     0.25 [0.1, 0.2, ..., 0.6]        -> 0.1  [0.3] (histogram distances are smaller)
#   max_euclidean_distance  1.5  [0.75, 1, 1.5, 2, 2.5, 3]   -> 2    [1.5]
#   Train objective, world: (MOTA + IDF1) / 2 = 0.783 (MOTA 0.742, IDF1 0.823); motion only 0.653; under the
#   2D objective 0.671. The CNN tune (Dec 13; `tune --from-config --embedder cnn`): 0.740 (0.708, 0.772).
# Protocol 4 (Dec 17, `tune --from-config --embedder cnn`, 1079 s; two new keys, candidates
#   second_stage_max_cosine_distance 2 (off) / 0.8 / 0.6 / 0.4 / 0.3 and second_stage_appearance_weight 0 / 0.5 / 1 /
#   2 / 4 m): from the values above it ended at the values below (0.786: MOTA 0.753, IDF1 0.820; motion only 0.727);
#   from the defaults at 0.770 (n_init 5, n_init_time 0.1, accel 0.5, veto 0.4, stitching over 1 s). The
#   histogram's tune from its values took only the veto 0.4 (0.782); no tune took the appearance cost.
tracker:
  n_init: 4
  n_init_time: 0.2
  max_age: 1.0
  accel_noise_xy: 0.5
  max_cosine_distance: 0.2
  max_euclidean_distance: 2.0
  second_stage_max_cosine_distance: 0.6
  # protocol 14's tune, after min_track_detections took 10: the same-source duplicate rule (tracker.h rule 7;
  # protocol 13 left it off offline, +0.0028 under the margin) at 1 m (0.836 -> 0.839)
  same_source_duplicate_distance: 1.0

# ---- The online rows (protocol 6, above; cli.online_run_config) ----------------------------------------------
# `tune --online --from-config` (Dec 17, 249 s): the online objective at the offline values was 0.611 (MOTA 0.559,
# IDF1 0.663); from them the descent ended at the values below, 0.702 (MOTA 0.641, IDF1 0.764; real 0.660,
# synthetic 0.828; motion only 0.634): n_init in hits again (n_init_time 0), max_age 3 s, veto 0.4, and coasting
# tracks shown for 0.5 s; from the defaults at 0.699 (acceleration 0.5, cosine 0.1, 3 m, veto 0.6, coast 0.25 s).
# Protocol 8 (the synthetic sets with persistent misses and box errors; `tune --online --from-config`, 175 s): the
# values above score 0.692 (MOTA 0.631, IDF1 0.753; real 0.660, synthetic 0.788) and no move gains; from the
# defaults the descent ends at 0.702 (MOTA 0.652, IDF1 0.753; real 0.677, synthetic 0.777; motion only 0.630) with
# acceleration 0.5, cosine 0.1, veto 0.4, 2 m and coasting shown for 0.5 s, n_init 3 hits and max_age 2.5 s (the
# defaults) -> the values below; the held-out benchmark run once with them.
# Protocol 13 (`tune --online --from-config`, 210 s): from these values and from the defaults alike the descent's
# one move is same_source_duplicate_distance 0.5 m: 0.703 -> 0.706 (MOTA 0.656, IDF1 0.755; real 0.677,
# synthetic 0.790; 0.75 / 1 m score up to 0.002 more, under the margin) -> added below.
# tracker: the whole tracker configuration of these rows (a key left out takes config/tracker.yaml's default).
online:
  tracker:
    n_init: 3
    n_init_time: 0.0
    max_age: 2.5
    accel_noise_xy: 0.5
    max_cosine_distance: 0.1
    max_euclidean_distance: 2.0
    second_stage_max_cosine_distance: 0.4
    same_source_duplicate_distance: 0.5   # protocol 13
  coast_output: 0.5

# ---- Wildtrack (benchmark.wildtrack.WildtrackConfig) --------------------------------------------------------
# Not tuned (no train split of Wildtrack exists): config/tracker.yaml's defaults, reasoned pixel noise.
wildtrack:
  pixel_sigma: 3.0          # px, HD (1920 x 1080) annotated boxes
  pixel_sigma_rel: 0.02
  sigma_z: 0.1
  max_range: 60.0           # m from the grid origin; farther foot points (near a horizon) are dropped
  merge_distance: 1.0       # m, per-camera tracks merged afterwards: mean distance over common frames
  merge_min_overlap: 2      # frames the two tracks must coexist
  tracker: {}
