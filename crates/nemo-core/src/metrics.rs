//! Evaluation metrics as AvatarPoser and AGRoL compute them — the same definitions, keys and
//! order as `python/nemo_torch/metrics.py`, so `nemo eval` and `python -m nemo_torch.eval`
//! agree. Each metric per sequence first, then the mean over sequences.

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::rotation::quat_to_axis_angle;
use crate::skeleton::{JOINT_COUNT, parts};

/// One sequence's (or the mean's) metrics; the JSON keys are the contract.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Metrics {
    pub mpjre_deg: f64,
    pub mpjpe_cm: f64,
    pub mpjve_cm_s: f64,
    pub jitter_1e2_m_s3: f64,
    pub upper_mpjpe_cm: f64,
    pub lower_mpjpe_cm: f64,
    pub hh_mpjpe_cm: f64,
    pub upper_mpjve_cm_s: f64,
    pub lower_mpjve_cm_s: f64,
    pub hh_mpjve_cm_s: f64,
}

/// The mean over sequences, with counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Summary {
    #[serde(flatten)]
    pub metrics: Metrics,
    pub frames: usize,
    pub clips: usize,
}

fn mean_over(err: &[[f64; JOINT_COUNT]], joints: &[usize]) -> f64 {
    if err.is_empty() {
        return 0.0;
    }
    let sum: f64 = err.iter().map(|e| joints.iter().map(|j| e[*j]).sum::<f64>()).sum();
    sum / (err.len() * joints.len()) as f64
}

/// Metrics of one sequence: predicted and true local rotations (root first) and world joint
/// positions [m] per frame, at `fps`.
pub fn sequence_metrics(
    pred_rot: &[[Quat; JOINT_COUNT]],
    gt_rot: &[[Quat; JOINT_COUNT]],
    pred_p: &[[Vec3; JOINT_COUNT]],
    gt_p: &[[Vec3; JOINT_COUNT]],
    fps: f64,
) -> Metrics {
    let all: Vec<usize> = (0..JOINT_COUNT).collect();
    let pi = std::f64::consts::PI;
    let mut rot_sum = 0.0f64;
    for (p, g) in pred_rot.iter().zip(gt_rot) {
        for j in 1..JOINT_COUNT {
            let (a, b) = (quat_to_axis_angle(p[j]), quat_to_axis_angle(g[j]));
            for k in 0..3 {
                let d = f64::from(a[k]) - f64::from(b[k]);
                rot_sum += ((d + pi).rem_euclid(2.0 * pi) - pi).abs();
            }
        }
    }
    let mpjre_deg = (rot_sum / (pred_rot.len().max(1) * 21 * 3) as f64).to_degrees();
    let dist = |a: Vec3, b: Vec3| f64::from((a - b).length());
    let err: Vec<[f64; JOINT_COUNT]> =
        pred_p.iter().zip(gt_p).map(|(p, g)| std::array::from_fn(|j| dist(p[j], g[j]))).collect();
    let verr: Vec<[f64; JOINT_COUNT]> = (1..pred_p.len())
        .map(|t| {
            std::array::from_fn(|j| {
                f64::from(((pred_p[t][j] - pred_p[t - 1][j]) - (gt_p[t][j] - gt_p[t - 1][j])).length()) * fps
            })
        })
        .collect();
    let jitter: Vec<[f64; JOINT_COUNT]> = (3..pred_p.len())
        .map(|t| {
            std::array::from_fn(|j| {
                let p = |k: usize| pred_p[k][j].as_dvec3();
                (p(t) - 3.0 * p(t - 1) + 3.0 * p(t - 2) - p(t - 3)).length() * fps.powi(3)
            })
        })
        .collect();
    Metrics {
        mpjre_deg,
        mpjpe_cm: mean_over(&err, &all) * 100.0,
        mpjve_cm_s: mean_over(&verr, &all) * 100.0,
        jitter_1e2_m_s3: mean_over(&jitter, &all) / 100.0,
        upper_mpjpe_cm: mean_over(&err, &parts::UPPER) * 100.0,
        lower_mpjpe_cm: mean_over(&err, &parts::LOWER) * 100.0,
        hh_mpjpe_cm: mean_over(&err, &parts::HEAD_AND_HANDS) * 100.0,
        upper_mpjve_cm_s: mean_over(&verr, &parts::UPPER) * 100.0,
        lower_mpjve_cm_s: mean_over(&verr, &parts::LOWER) * 100.0,
        hh_mpjve_cm_s: mean_over(&verr, &parts::HEAD_AND_HANDS) * 100.0,
    }
}

/// The mean over sequences.
pub fn mean_over_sequences(per_sequence: &[Metrics], frames: usize) -> Summary {
    let n = per_sequence.len().max(1) as f64;
    let m = |f: fn(&Metrics) -> f64| per_sequence.iter().map(f).sum::<f64>() / n;
    Summary {
        metrics: Metrics {
            mpjre_deg: m(|x| x.mpjre_deg),
            mpjpe_cm: m(|x| x.mpjpe_cm),
            mpjve_cm_s: m(|x| x.mpjve_cm_s),
            jitter_1e2_m_s3: m(|x| x.jitter_1e2_m_s3),
            upper_mpjpe_cm: m(|x| x.upper_mpjpe_cm),
            lower_mpjpe_cm: m(|x| x.lower_mpjpe_cm),
            hh_mpjpe_cm: m(|x| x.hh_mpjpe_cm),
            upper_mpjve_cm_s: m(|x| x.upper_mpjve_cm_s),
            lower_mpjve_cm_s: m(|x| x.lower_mpjve_cm_s),
            hh_mpjve_cm_s: m(|x| x.hh_mpjve_cm_s),
        },
        frames,
        clips: per_sequence.len(),
    }
}

/// The arm joints a hand's re-entry can jerk: shoulder, elbow, wrist (left, right).
pub const ARM_JOINTS: [[usize; 3]; 2] = [[16, 18, 20], [17, 19, 21]];

/// Re-entry jumps of one sequence: at every frame t > 0 where a hand is tracked after being
/// hidden at t − 1, the largest displacement from t − 1 to t of that arm's shoulder, elbow and
/// wrist [m], for the prediction and for the ground truth at the same frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReentryJumps {
    pub predicted_m: Vec<f64>,
    pub ground_truth_m: Vec<f64>,
    /// The largest frame-to-frame displacement over the re-entry frame and the
    /// [`REENTRY_WINDOW_FRAMES`] − 1 after it (while the hand stays tracked): a jump that a
    /// smoother merely postpones shows here.
    pub predicted_window_m: Vec<f64>,
    pub ground_truth_window_m: Vec<f64>,
    /// The same over frames [`REENTRY_WINDOW_FRAMES`] … [`SETTLE_WINDOW_FRAMES`] − 1 after
    /// the re-entry (while the hand stays tracked, where the clip is that long): a jump that
    /// a fit settling onto the hand after its easing would make shows here.
    pub predicted_settle_m: Vec<f64>,
    pub ground_truth_settle_m: Vec<f64>,
}

/// Frames (at 60 Hz: 1/6 s) over which [`ReentryJumps`] also looks for a postponed jump.
pub const REENTRY_WINDOW_FRAMES: usize = 10;
/// Frames (at 60 Hz: 2/3 s) from a re-entry through which [`ReentryJumps`] looks for a jump
/// after the first window.
pub const SETTLE_WINDOW_FRAMES: usize = 40;

impl ReentryJumps {
    pub fn of_sequence(pred_p: &[[Vec3; JOINT_COUNT]], gt_p: &[[Vec3; JOINT_COUNT]], tracked: &[[bool; 2]]) -> Self {
        let mut out = Self::default();
        let n = pred_p.len().min(gt_p.len()).min(tracked.len());
        let jump = |p: &[[Vec3; JOINT_COUNT]], t: usize, arm: &[usize; 3]| {
            arm.iter().map(|&j| f64::from((p[t][j] - p[t - 1][j]).length())).fold(0.0, f64::max)
        };
        // The largest jump, predicted and true, over frames `from..to` after the re-entry at `t`
        // while the hand stays tracked (`None`: it was not tracked that long).
        let largest = |t: usize, hand: usize, arm: &[usize; 3], from: usize, to: usize| {
            let frames = (t..(t + to).min(n)).take_while(|&k| tracked[k][hand]).skip(from);
            frames.fold(None, |most: Option<(f64, f64)>, k| {
                let (p, g) = most.unwrap_or((0.0, 0.0));
                Some((p.max(jump(pred_p, k, arm)), g.max(jump(gt_p, k, arm))))
            })
        };
        for t in 1..n {
            for (hand, arm) in ARM_JOINTS.iter().enumerate() {
                if tracked[t][hand] && !tracked[t - 1][hand] {
                    out.predicted_m.push(jump(pred_p, t, arm));
                    out.ground_truth_m.push(jump(gt_p, t, arm));
                    let (p, g) = largest(t, hand, arm, 0, REENTRY_WINDOW_FRAMES).unwrap_or((0.0, 0.0));
                    out.predicted_window_m.push(p);
                    out.ground_truth_window_m.push(g);
                    if let Some((p, g)) = largest(t, hand, arm, REENTRY_WINDOW_FRAMES, SETTLE_WINDOW_FRAMES) {
                        out.predicted_settle_m.push(p);
                        out.ground_truth_settle_m.push(g);
                    }
                }
            }
        }
        out
    }

    pub fn extend(&mut self, other: &Self) {
        self.predicted_m.extend_from_slice(&other.predicted_m);
        self.ground_truth_m.extend_from_slice(&other.ground_truth_m);
        self.predicted_window_m.extend_from_slice(&other.predicted_window_m);
        self.ground_truth_window_m.extend_from_slice(&other.ground_truth_window_m);
        self.predicted_settle_m.extend_from_slice(&other.predicted_settle_m);
        self.ground_truth_settle_m.extend_from_slice(&other.ground_truth_settle_m);
    }

    pub fn events(&self) -> usize {
        self.predicted_m.len()
    }

    /// Mean over the events (pooled over sequences: a clip with many re-entries weighs by them),
    /// in cm, predicted and ground truth; `None` when no hand re-enters.
    pub fn mean_cm(&self) -> Option<(f64, f64)> {
        Self::means_cm(&self.predicted_m, &self.ground_truth_m)
    }

    /// [`Self::mean_cm`] of the window maxima.
    pub fn window_mean_cm(&self) -> Option<(f64, f64)> {
        Self::means_cm(&self.predicted_window_m, &self.ground_truth_window_m)
    }

    /// Mean over the re-entries whose hand stayed tracked past the first window, of the largest
    /// displacement after it (`SETTLE_WINDOW_FRAMES`), and how many those were.
    pub fn settle_mean_cm(&self) -> Option<(f64, f64, usize)> {
        let (p, g) = Self::means_cm(&self.predicted_settle_m, &self.ground_truth_settle_m)?;
        Some((p, g, self.predicted_settle_m.len()))
    }

    fn means_cm(predicted_m: &[f64], ground_truth_m: &[f64]) -> Option<(f64, f64)> {
        let n = predicted_m.len();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / n as f64 * 100.0;
        (n > 0).then(|| (mean(predicted_m), mean(ground_truth_m)))
    }
}

/// Frames (at 60 Hz: 0.25 s) after which a tracked hand counts as settled on its observation
/// ([`TrackedHandErrors`]).
pub const SETTLED_FRAMES: usize = 15;
/// Frames after a re-entry (2 s at 60 Hz) that [`TrackedHandErrors::curve_cm`] follows.
pub const SETTLING_CURVE_FRAMES: usize = 120;

/// How far each tracked hand's predicted wrist is from the observed (true) wrist, by how long
/// the hand has been tracked: what a user sees as "the avatar's hand is not on mine".
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedHandErrors {
    /// Wrist errors [m] of every hand-frame tracked for at least [`SETTLED_FRAMES`] without a
    /// break (since it came back, or since the clip began).
    pub settled_m: Vec<f64>,
    /// Wrist errors [m] at each frame 0, 1, …, [`SETTLING_CURVE_FRAMES`] − 1 after a re-entry
    /// (frame 0 is the first tracked frame), while the hand stays tracked.
    pub since_reentry_m: Vec<Vec<f64>>,
}

impl Default for TrackedHandErrors {
    /// No frames yet, with the curve's [`SETTLING_CURVE_FRAMES`] bins (so merging is one zip).
    fn default() -> Self {
        Self { settled_m: Vec::new(), since_reentry_m: vec![Vec::new(); SETTLING_CURVE_FRAMES] }
    }
}

impl TrackedHandErrors {
    pub fn of_sequence(pred_p: &[[Vec3; JOINT_COUNT]], gt_p: &[[Vec3; JOINT_COUNT]], tracked: &[[bool; 2]]) -> Self {
        let mut out = Self::default();
        let n = pred_p.len().min(gt_p.len()).min(tracked.len());
        for (hand, wrist) in [(0, ARM_JOINTS[0][2]), (1, ARM_JOINTS[1][2])] {
            // Frames tracked without a break, and whether the run began with a re-entry.
            let (mut run, mut after_reentry) = (0usize, false);
            for t in 0..n {
                if !tracked[t][hand] {
                    (run, after_reentry) = (0, true);
                    continue;
                }
                let error_m = f64::from((pred_p[t][wrist] - gt_p[t][wrist]).length());
                if after_reentry && run < SETTLING_CURVE_FRAMES {
                    out.since_reentry_m[run].push(error_m);
                }
                run += 1;
                if run > SETTLED_FRAMES {
                    out.settled_m.push(error_m);
                }
            }
        }
        out
    }

    pub fn extend(&mut self, other: &Self) {
        self.settled_m.extend_from_slice(&other.settled_m);
        for (mine, theirs) in self.since_reentry_m.iter_mut().zip(&other.since_reentry_m) {
            mine.extend_from_slice(theirs);
        }
    }

    /// The median settled wrist error [cm] (`tracked_hand_settled_cm`); `None` when no hand
    /// is ever tracked that long.
    pub fn settled_median_cm(&self) -> Option<f64> {
        median(&self.settled_m).map(|m| m * 100.0)
    }

    /// The median wrist error [cm] at each frame after a re-entry; `None` where no hand was
    /// still tracked that many frames after coming back.
    pub fn curve_cm(&self) -> Vec<Option<f64>> {
        self.since_reentry_m.iter().map(|v| median(v).map(|m| m * 100.0)).collect()
    }
}

fn median(v: &[f64]) -> Option<f64> {
    let mut sorted = v.to_vec();
    sorted.sort_by(f64::total_cmp);
    (!sorted.is_empty()).then(|| sorted[sorted.len() / 2])
}

/// The Markdown table the Python evaluation prints, one row per (label, summary).
pub fn markdown_table(rows: &[(String, Summary)]) -> String {
    let mut s = String::from(
        "| model | MPJRE ° | MPJPE cm | MPJVE cm/s | Jitter 10² m/s³ | upper MPJPE | lower MPJPE | head&hands MPJPE | upper MPJVE | lower MPJVE | head&hands MPJVE |\n",
    );
    s += &format!("|{}\n", "---|".repeat(11));
    for (label, sum) in rows {
        let m = &sum.metrics;
        let v = [
            m.mpjre_deg,
            m.mpjpe_cm,
            m.mpjve_cm_s,
            m.jitter_1e2_m_s3,
            m.upper_mpjpe_cm,
            m.lower_mpjpe_cm,
            m.hh_mpjpe_cm,
            m.upper_mpjve_cm_s,
            m.lower_mpjve_cm_s,
            m.hh_mpjve_cm_s,
        ];
        s += &format!("| {label} | {} |\n", v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(" | "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(t: usize) -> (Vec<[Quat; JOINT_COUNT]>, Vec<[Vec3; JOINT_COUNT]>) {
        (vec![[Quat::IDENTITY; JOINT_COUNT]; t], vec![[Vec3::ZERO; JOINT_COUNT]; t])
    }

    #[test]
    fn constant_offset_and_a_moving_wrist() {
        let (r, p) = still(6);
        let mut q = p.clone();
        for f in &mut q {
            for j in f.iter_mut() {
                j.x += 0.03;
            }
        }
        let m = sequence_metrics(&r, &r, &q, &p, 60.0);
        assert!((m.mpjpe_cm - 3.0).abs() < 1e-5 && m.mpjve_cm_s.abs() < 1e-6 && (m.hh_mpjpe_cm - 3.0).abs() < 1e-5);
        let mut w = p.clone();
        for (t, f) in w.iter_mut().enumerate() {
            f[20].y = 0.01 * t as f32;
        }
        let m = sequence_metrics(&r, &r, &w, &p, 60.0);
        assert!((m.mpjve_cm_s - 60.0 / 22.0).abs() < 1e-3, "{}", m.mpjve_cm_s);
        assert!((m.hh_mpjve_cm_s - 20.0).abs() < 1e-3);
        assert!(m.jitter_1e2_m_s3.abs() < 1e-2, "constant velocity: {}", m.jitter_1e2_m_s3);
    }

    #[test]
    fn rotation_error_skips_the_root_and_wraps() {
        let (r, p) = still(2);
        let mut pred = r.clone();
        let mut gt = r.clone();
        for f in 0..2 {
            pred[f][0] = Quat::from_rotation_x(1.0);
            pred[f][5] = Quat::from_rotation_z(std::f32::consts::PI - 0.01);
            gt[f][5] = Quat::from_rotation_z(-std::f32::consts::PI + 0.01);
        }
        let m = sequence_metrics(&pred, &gt, &p, &p, 60.0);
        assert!((m.mpjre_deg - 0.02f64.to_degrees() / 63.0).abs() < 1e-3, "{}", m.mpjre_deg);
    }

    #[test]
    fn reentry_jump_counts_only_frames_where_a_hand_comes_back() {
        let (_, p) = still(5);
        let mut moved = p.clone();
        moved[3][18].x = 0.05; // the left elbow jumps 5 cm at frame 3
        moved[4][18].x = 0.05;
        let tracked = [[true, false], [false, false], [false, true], [true, true], [true, true]];
        let j = ReentryJumps::of_sequence(&moved, &p, &tracked);
        // Events: right hand at frame 2, left hand at frame 3.
        assert_eq!(j.events(), 2);
        assert_eq!(j.predicted_m, vec![0.0, f64::from(0.05f32)]);
        assert_eq!(j.ground_truth_m, vec![0.0, 0.0]);
        let (pred_cm, gt_cm) = j.mean_cm().unwrap_or_default();
        assert!((pred_cm - 2.5).abs() < 1e-5 && gt_cm == 0.0);
        assert!(ReentryJumps::of_sequence(&p, &p, &[[true, true]; 5]).mean_cm().is_none());
        // A jump one frame after the re-entry shows in the window, not at the re-entry frame.
        let mut late = p.clone();
        late[4][18].x = 0.05;
        let j = ReentryJumps::of_sequence(&late, &p, &tracked);
        assert_eq!(j.predicted_m, vec![0.0, 0.0]);
        assert_eq!(j.predicted_window_m, vec![0.0, f64::from(0.05f32)]); // the right arm does not move
        assert!(j.settle_mean_cm().is_none(), "no hand stays tracked past the first window");
    }

    /// A jump 20 frames after a re-entry is past the first window and inside the settle window.
    #[test]
    fn a_late_jump_shows_in_the_settle_window_only() {
        let (_, p) = still(60);
        let mut late = p.clone();
        for frame in late.iter_mut().skip(21) {
            frame[18].x = 0.05;
        }
        let tracked: Vec<[bool; 2]> = (0..60).map(|t| [t != 0, true]).collect();
        let j = ReentryJumps::of_sequence(&late, &p, &tracked);
        assert_eq!(j.events(), 1);
        assert_eq!(j.predicted_window_m, vec![0.0]);
        let (pred_cm, gt_cm, events) = j.settle_mean_cm().unwrap_or_default();
        assert!((pred_cm - 5.0).abs() < 1e-4 && gt_cm == 0.0 && events == 1, "{pred_cm} {gt_cm} {events}");
    }

    /// A hand hidden for frames 3–5 and back from 6: the curve starts at 6 with its error
    /// there, the settled errors are the frames after 15 tracked ones (from the start, and
    /// from the return), and the other hand, always tracked, settles from frame 15.
    #[test]
    fn tracked_hand_errors_follow_time_since_the_return() {
        let n = 40;
        let gt = vec![[Vec3::ZERO; JOINT_COUNT]; n];
        let pred: Vec<[Vec3; JOINT_COUNT]> = (0..n)
            .map(|t| {
                let mut p = [Vec3::ZERO; JOINT_COUNT];
                p[ARM_JOINTS[0][2]] = Vec3::new(0.01 * t as f32, 0.0, 0.0);
                p[ARM_JOINTS[1][2]] = Vec3::new(0.0, 0.02, 0.0);
                p
            })
            .collect();
        let tracked: Vec<[bool; 2]> = (0..n).map(|t| [!(3..6).contains(&t), true]).collect();
        let e = TrackedHandErrors::of_sequence(&pred, &gt, &tracked);
        assert!((e.since_reentry_m[0][0] - 0.06).abs() < 1e-6, "{:?}", e.since_reentry_m[0]);
        assert_eq!(e.since_reentry_m[1].len(), 1);
        assert!(e.since_reentry_m[n - 6].is_empty(), "the curve stops where the clip does");
        // Left: frames 6 + 15 = 21 … 39 (19 frames); right: 15 … 39 (25 frames).
        assert_eq!(e.settled_m.len(), 19 + 25);
        assert!(e.settled_m.iter().any(|&v| (v - 0.21).abs() < 1e-6));
        assert!(!e.settled_m.iter().any(|&v| (v - 0.20).abs() < 1e-6), "frame 20 is only 14 frames after the return");
        assert!((e.settled_median_cm().unwrap_or(0.0) - 2.0).abs() < 1e-4);
    }

    #[test]
    fn json_keys_are_the_contract() {
        let s = serde_json::to_value(mean_over_sequences(&[Metrics::default()], 10)).unwrap_or_default();
        let mut keys: Vec<&str> = s.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
        keys.sort();
        let mut want = vec![
            "mpjre_deg",
            "mpjpe_cm",
            "mpjve_cm_s",
            "jitter_1e2_m_s3",
            "upper_mpjpe_cm",
            "lower_mpjpe_cm",
            "hh_mpjpe_cm",
            "upper_mpjve_cm_s",
            "lower_mpjve_cm_s",
            "hh_mpjve_cm_s",
            "frames",
            "clips",
        ];
        want.sort();
        assert_eq!(keys, want);
    }
}
