//! The Rust forward pass against PyTorch, on the committed fixtures in `tests/golden/`
//! (written by `python -m nemo_torch.golden --weights weights/nemo.pt --prepared
//! .cache/train.safetensors`; re-run it whenever the weights or the fixture format change).
//! Layer by layer and frame by frame, every value within 1e-5 absolute; then determinism.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nemo_core::model::{HmdNemo, NetworkOutput, Session, SessionBatch, Trace};
use nemo_core::nn::{
    AttentionScratch, EncoderLayer, EncoderScratch, GruCell, GruScratch, LayerNorm, Linear, MultiheadAttention,
    WeightStore,
};
use nemo_core::tensor::Tensor;
use nemo_core::tensor::compute::Compute;
use nemo_core::tensor::kernels::Path as KernelPath;
use nemo_core::tensor::math;

const TOLERANCE: f32 = 1e-5;
const FORMAT_VERSION: &str = "1";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn fixture(name: &str) -> (BTreeMap<String, Tensor>, BTreeMap<String, String>) {
    let path = root().join("tests/golden").join(name);
    let bytes = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; regenerate with python -m nemo_torch.golden", path.display()));
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap_or_else(|e| panic!("{e}"));
    let meta: BTreeMap<String, String> = meta.metadata().clone().unwrap_or_default().into_iter().collect();
    assert_eq!(
        meta.get("format_version").map(String::as_str),
        Some(FORMAT_VERSION),
        "{name}: fixture format changed; regenerate with {}",
        meta.get("regenerate").cloned().unwrap_or_default()
    );
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = st.names().into_iter().map(str::to_string).collect();
    let tensors = names
        .into_iter()
        .map(|n| {
            let v = st.tensor(&n).unwrap_or_else(|e| panic!("{e}"));
            let data: Vec<f32> = match v.dtype() {
                safetensors::Dtype::F32 => {
                    v.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
                }
                safetensors::Dtype::U8 => v.data().iter().map(|b| f32::from(*b)).collect(),
                other => panic!("{n}: dtype {other:?}"),
            };
            let t = Tensor::new(v.shape().to_vec(), data).unwrap_or_else(|e| panic!("{e}"));
            (n, t)
        })
        .collect();
    (tensors, meta)
}

fn max_abs(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn check(what: &str, got: &[f32], want: &[f32]) -> f32 {
    let d = max_abs(got, want);
    assert!(d <= TOLERANCE, "{what}: max |Rust − PyTorch| = {d:e} > {TOLERANCE:e}");
    d
}

fn sub_store(t: &BTreeMap<String, Tensor>, prefix: &str) -> WeightStore {
    let inner = t
        .iter()
        .filter_map(|(k, v)| {
            k.strip_prefix(&format!("{prefix}."))
                .filter(|k| !k.starts_with("input") && !k.starts_with("output") && !k.starts_with("hidden"))
                .map(|k| (k.to_string(), v.clone()))
        })
        .collect();
    WeightStore::new(prefix, inner)
}

#[test]
fn layers_match_pytorch() {
    let (t, _) = fixture("layers.safetensors");
    let get = |n: &str| t.get(n).unwrap_or_else(|| panic!("fixture lacks {n}")).data().to_vec();
    for path in KernelPath::available() {
        let c = Compute::serial(path);
        let store = sub_store(&t, "linear");
        let lin = Linear::load(&store.root(), 37, 19);
        store.finish().unwrap_or_else(|e| panic!("{e}"));
        let mut y = vec![0.0; 5 * 19];
        lin.forward_tokens(&c, &get("linear.input"), 5, &mut y);
        let d_lin = check("nn.Linear", &y, &get("linear.output"));

        let store = sub_store(&t, "gru");
        let gru = GruCell::load(&store.root(), 33, 24);
        store.finish().unwrap_or_else(|e| panic!("{e}"));
        let (x, h0, want) = (get("gru.input"), get("gru.hidden"), get("gru.output"));
        // One row at a time, then all three rows as one batch.
        let mut s = GruScratch::new(24, 3);
        let mut d_gru = 0.0f32;
        for b in 0..3 {
            let mut h = h0[b * 24..(b + 1) * 24].to_vec();
            gru.step(&c, &x[b * 33..(b + 1) * 33], &mut h, 1, &mut s);
            d_gru = d_gru.max(check("nn.GRUCell", &h, &want[b * 24..(b + 1) * 24]));
        }
        let mut h = h0.clone();
        gru.step(&c, &x, &mut h, 3, &mut s);
        d_gru = d_gru.max(check("nn.GRUCell, 3 rows", &h, &want));

        let store = sub_store(&t, "mha");
        let mha = MultiheadAttention::load(&store.root(), 64, 4);
        store.finish().unwrap_or_else(|e| panic!("{e}"));
        let (x, want) = (get("mha.input"), get("mha.output"));
        let mut s = AttentionScratch::new(2, 5, 64);
        let mut d_mha = 0.0f32;
        for b in 0..2 {
            let mut y = vec![0.0; 5 * 64];
            mha.forward(&c, &x[b * 320..(b + 1) * 320], 1, 5, &mut y, &mut s);
            d_mha = d_mha.max(check("nn.MultiheadAttention", &y, &want[b * 320..(b + 1) * 320]));
        }
        let mut y = vec![0.0; 2 * 5 * 64];
        mha.forward(&c, &x, 2, 5, &mut y, &mut s);
        d_mha = d_mha.max(check("nn.MultiheadAttention, 2 sequences", &y, &want));

        let store = sub_store(&t, "encoder_layer");
        let enc = EncoderLayer::load(&store.root(), 64, 4, 128);
        store.finish().unwrap_or_else(|e| panic!("{e}"));
        let (x, want) = (get("encoder_layer.input"), get("encoder_layer.output"));
        let mut s = EncoderScratch::new(2, 5, 64, 128);
        let mut d_enc = 0.0f32;
        for b in 0..2 {
            let mut y = x[b * 320..(b + 1) * 320].to_vec();
            enc.forward_in_place(&c, &mut y, 1, 5, &mut s);
            d_enc = d_enc.max(check("nn.TransformerEncoderLayer", &y, &want[b * 320..(b + 1) * 320]));
        }
        let mut y = x.clone();
        enc.forward_in_place(&c, &mut y, 2, 5, &mut s);
        d_enc = d_enc.max(check("nn.TransformerEncoderLayer, 2 sequences", &y, &want));

        let store = sub_store(&t, "layer_norm");
        let norm = LayerNorm::load(&store.root(), 64);
        store.finish().unwrap_or_else(|e| panic!("{e}"));
        let mut y = get("layer_norm.input");
        norm.forward_in_place(&c, &mut y);
        let d_norm = check("nn.LayerNorm", &y, &get("layer_norm.output"));

        let x = get("act.input");
        let d_tanh = check("tanh", &x.iter().map(|v| math::tanh(*v)).collect::<Vec<_>>(), &get("act.tanh"));
        let d_sig = check("sigmoid", &x.iter().map(|v| math::sigmoid(*v)).collect::<Vec<_>>(), &get("act.sigmoid"));
        println!(
            "{path:?}: max |Rust − PyTorch|: Linear {d_lin:e}, GRUCell {d_gru:e}, MHA {d_mha:e}, EncoderLayer {d_enc:e}, LayerNorm {d_norm:e}, tanh {d_tanh:e}, sigmoid {d_sig:e}"
        );
    }
}

fn model() -> HmdNemo {
    HmdNemo::load(&root().join("weights/nemo.pt")).unwrap_or_else(|e| panic!("{e}"))
}

fn frame_inputs(t: &BTreeMap<String, Tensor>, f: usize) -> ([f32; 90], [bool; 2]) {
    let feats = t["input.features"].data();
    let obs = t["input.observed"].data();
    (std::array::from_fn(|k| feats[f * 90 + k]), [obs[2 * f] != 0.0, obs[2 * f + 1] != 0.0])
}

#[test]
fn every_intermediate_of_an_ht_stream_matches_pytorch() {
    let (t, meta) = fixture("nemo_ht_stream.safetensors");
    assert_eq!(
        meta.get("weights").map(String::as_str),
        Some("nemo.pt"),
        "fixtures made from other weights; regenerate"
    );
    let model = model();
    let frames = t["input.features"].shape()[0];
    let mut worst: BTreeMap<&str, f32> = BTreeMap::new();
    let mut session = Session::with_path(&model, KernelPath::detect());
    for f in 0..frames {
        let (features, observed) = frame_inputs(&t, f);
        let mut trace = Trace::default();
        let out = session.step_features(&features, observed, Some(&mut trace)).clone();
        let row = |name: &str| -> Vec<f32> {
            let tensor = &t[&format!("output.{name}")];
            let per = tensor.len() / tensor.shape()[0];
            tensor.data()[f * per..(f + 1) * per].to_vec()
        };
        let mut cmp = |name: &'static str, got: &[f32], want: Vec<f32>| {
            let d = check(&format!("frame {f} {name}"), got, &want);
            let w = worst.entry(name).or_insert(0.0);
            *w = w.max(d);
        };
        if f == 0 {
            cmp("initial_hidden", &trace.initial_hidden, t["output.initial_hidden"].data().to_vec());
        }
        cmp("embedding", &trace.embedding, row("embedding"));
        cmp("gru_input", &trace.gru_input, row("gru_input"));
        cmp("hidden", &trace.hidden, row("hidden"));
        for (l, name) in
            ["encoder_layer0", "encoder_layer1", "encoder_layer2", "encoder_layer3"].into_iter().enumerate()
        {
            cmp(name, &trace.encoder_layers[l], row(name));
        }
        cmp("next_token", &trace.next_token, row("next_token"));
        cmp("forecast", &out.forecast.concat(), row("forecast"));
        cmp("rot6d", &out.pose[..132], row("rot6d"));
        cmp("root_m", &out.pose[132..], row("root_m"));
    }
    println!("max |Rust − PyTorch| over {frames} frames: {worst:?}");
}

/// A stream's outputs as one row: pose (rot6d + root), then both forecasts.
fn append(out: &mut Vec<f32>, o: &NetworkOutput) {
    out.extend_from_slice(&o.pose);
    out.extend_from_slice(&o.forecast.concat());
}

fn run_session(session: &mut Session, t: &BTreeMap<String, Tensor>, frames: std::ops::Range<usize>) -> Vec<f32> {
    let mut out = Vec::with_capacity(frames.len() * 153);
    for f in frames {
        let (features, observed) = frame_inputs(t, f);
        append(&mut out, session.step_features(&features, observed, None));
    }
    out
}

fn run_long(model: &HmdNemo, path: KernelPath, t: &BTreeMap<String, Tensor>, frames: usize) -> Vec<f32> {
    run_session(&mut Session::with_path(model, path), t, 0..frames)
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn a_whole_log_of_1200_frames_matches_pytorch() {
    let (t, _) = fixture("nemo_ht_long.safetensors");
    let model = model();
    let frames = t["input.features"].shape()[0];
    assert!(frames >= 1000);
    let got = run_long(&model, KernelPath::detect(), &t, frames);
    let mut want = Vec::with_capacity(got.len());
    for f in 0..frames {
        want.extend_from_slice(&t["output.rot6d"].data()[f * 132..(f + 1) * 132]);
        want.extend_from_slice(&t["output.root_m"].data()[f * 3..(f + 1) * 3]);
        want.extend_from_slice(&t["output.forecast"].data()[f * 18..(f + 1) * 18]);
    }
    let d = check("1200-frame stream", &got, &want);
    println!("max |Rust − PyTorch| over {frames} frames (pose, root, forecasts): {d:e}");
}

#[test]
fn same_bits_every_time_on_every_kernel_path_and_from_either_checkpoint_format() {
    // 300 frames: the portable path's fused multiply-adds are software on most builds.
    let (t, _) = fixture("nemo_ht_long.safetensors");
    let model = model();
    let frames = 300;
    let reference = run_long(&model, KernelPath::Scalar, &t, frames);
    for path in KernelPath::available() {
        for _ in 0..2 {
            let again = run_long(&model, path, &t, frames);
            assert!(same_bits(&again, &reference), "{path:?} differs from the scalar path");
        }
    }
    let from_safetensors = HmdNemo::load(&root().join("weights/nemo.safetensors")).unwrap_or_else(|e| panic!("{e}"));
    let other = run_long(&from_safetensors, KernelPath::detect(), &t, frames);
    assert!(same_bits(&other, &reference), ".pt and .safetensors give other bits");
}

#[test]
fn threads_and_batching_never_change_a_bit() {
    let (t, _) = fixture("nemo_ht_long.safetensors");
    let model = model();
    let frames = 240;
    for path in KernelPath::available().into_iter().filter(|p| *p != KernelPath::Scalar) {
        let reference = run_long(&model, path, &t, frames);
        for threads in [2, 3] {
            let mut session = Session::with_path(&model, path);
            session.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                same_bits(&run_session(&mut session, &t, 0..frames), &reference),
                "{path:?}: {threads} threads differ from 1"
            );
        }
        // Nine streams, each starting at its own frame of the fixture (other inputs, other
        // hands visible), stepped together on 1 thread, 2 (split by streams: 5 + 4) and 3
        // (split per product), against each stream alone.
        let streams = 9;
        let start = |k: usize| k * 89;
        let alone: Vec<Vec<f32>> = (0..streams)
            .map(|k| run_session(&mut Session::with_path(&model, path), &t, start(k)..start(k) + frames))
            .collect();
        for threads in [1, 2, 3] {
            let mut batch = SessionBatch::with_path(&model, path, streams);
            batch.set_threads(threads).unwrap_or_else(|e| panic!("{e}"));
            let mut got = vec![Vec::new(); streams];
            for f in 0..frames {
                let inputs: Vec<_> = (0..streams).map(|k| frame_inputs(&t, start(k) + f)).collect();
                let features: Vec<[f32; 90]> = inputs.iter().map(|i| i.0).collect();
                let observed: Vec<[bool; 2]> = inputs.iter().map(|i| i.1).collect();
                let outs = batch.step_features(&features, &observed).unwrap_or_else(|e| panic!("{e}"));
                for (k, o) in outs.iter().enumerate() {
                    append(&mut got[k], o);
                }
            }
            for k in 0..streams {
                assert!(
                    same_bits(&got[k], &alone[k]),
                    "{path:?}, {threads} threads: stream {k} of the batch differs from the stream alone"
                );
            }
        }
    }
}

#[test]
fn a_batch_refuses_the_wrong_number_of_frames() {
    let model = model();
    let mut batch = SessionBatch::new(&model, 3);
    let err = batch.step_features(&[[0.0; 90]; 2], &[[true; 2]; 2]).map(|_| ()).unwrap_err();
    assert_eq!(err.to_string(), "a batch of 3 streams was given 2 frames");
}

#[test]
fn bf16_weights_stay_close_to_f32_over_1200_frames() {
    let (t, _) = fixture("nemo_ht_long.safetensors");
    let model = model();
    let bf16 = model.to_bf16();
    let frames = t["input.features"].shape()[0];
    let path = KernelPath::detect();
    let full = run_long(&model, path, &t, frames);
    let half = run_long(&bf16, path, &t, frames);
    let (mut rot, mut root, mut forecast) = (0.0f32, 0.0f32, 0.0f32);
    for (a, b) in full.chunks_exact(153).zip(half.chunks_exact(153)) {
        let d = |r: std::ops::Range<usize>| r.map(|i| (a[i] - b[i]).abs()).fold(0.0f32, f32::max);
        rot = rot.max(d(0..132));
        root = root.max(d(132..135));
        forecast = forecast.max(d(135..153));
    }
    println!(
        "bf16 vs f32 weights over {frames} frames, max |Δ|: rot6d {rot:e}, root {root:e} m, forecast {forecast:e}"
    );
    // bf16 keeps 8 significant bits (relative rounding 2^-9 per weight): outputs move by
    // well under a percent of their range. With the embeddings rounded too (before
    // `to_bf16` kept them f32) nemo-v12 drifted 0.032 (rot6d) and 0.029 (forecast), which
    // these bounds catch; kept f32, v12 drifts 0.006 / 0.006, nemo-v14 0.007 / 0.010,
    // nemo-v16 0.007 / 0.006 and nemo-v18 0.004 / 0.005.
    assert!(
        rot < 0.02 && root < 0.005 && forecast < 0.02,
        "bf16 drifts from f32: rot6d {rot}, root {root}, forecast {forecast}"
    );
    // And bf16 is as deterministic as f32: same bits on every path.
    let scalar = run_long(&bf16, KernelPath::Scalar, &t, 120);
    assert!(same_bits(&scalar, &half[..scalar.len()]), "bf16: the portable path differs");
}

/// FNV-1a over the outputs' bits: a fingerprint of a stream's results.
fn fingerprint(values: &[f32]) -> u64 {
    values
        .iter()
        .flat_map(|v| v.to_bits().to_le_bytes())
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The same bits on every CPU: the fingerprint of 300 frames of the shipped weights, recorded
/// once (`NEMO_BLESS=1` rewrites it, after the weights change) and checked on whatever CPU
/// and kernel path runs the test — x86-64 with AVX-512 or AVX2, or aarch64 with NEON (CI on
/// x86; aarch64 under qemu, see BENCHMARKS.md).
#[test]
fn outputs_have_the_recorded_bits_on_every_cpu() {
    let (t, _) = fixture("nemo_ht_long.safetensors");
    let record = root().join("tests/golden/output_bits.json");
    let weights = std::fs::read(root().join("weights/nemo.pt")).unwrap_or_else(|e| panic!("weights/nemo.pt: {e}"));
    let weights_fp = format!(
        "{:016x}",
        weights.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
    );
    let model = model();
    let frames = 300;
    let got: Vec<String> = KernelPath::available()
        .into_iter()
        .map(|p| format!("{:016x}", fingerprint(&run_long(&model, p, &t, frames))))
        .collect();
    if std::env::var("NEMO_BLESS").is_ok_and(|v| v == "1") {
        let json = serde_json::json!({"weights_fnv1a64": weights_fp, "frames": frames, "outputs_fnv1a64": got[0]});
        std::fs::write(&record, serde_json::to_string_pretty(&json).unwrap_or_default() + "\n")
            .unwrap_or_else(|e| panic!("{}: {e}", record.display()));
    }
    let text = std::fs::read_to_string(&record)
        .unwrap_or_else(|e| panic!("{}: {e} (NEMO_BLESS=1 records it)", record.display()));
    let want: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", record.display()));
    assert_eq!(
        want["weights_fnv1a64"].as_str(),
        Some(weights_fp.as_str()),
        "weights/nemo.pt changed since the bits were recorded: rerun with NEMO_BLESS=1"
    );
    for (path, fp) in KernelPath::available().into_iter().zip(&got) {
        assert_eq!(want["outputs_fnv1a64"].as_str(), Some(fp.as_str()), "{path:?} gives other bits than recorded");
    }
}

#[test]
fn resetting_one_stream_of_a_split_batch_restarts_that_stream_only() {
    let (t, _) = fixture("nemo_ht_long.safetensors");
    let model = model();
    let (streams, frames, reset_at, which) = (9, 60, 30, 6);
    let mut batch = SessionBatch::new(&model, streams);
    batch.set_threads(2).unwrap_or_else(|e| panic!("{e}"));
    let mut got = vec![Vec::new(); streams];
    for f in 0..frames {
        if f == reset_at {
            batch.reset(which);
        }
        let inputs: Vec<_> = (0..streams).map(|k| frame_inputs(&t, k * 50 + f)).collect();
        let features: Vec<[f32; 90]> = inputs.iter().map(|i| i.0).collect();
        let observed: Vec<[bool; 2]> = inputs.iter().map(|i| i.1).collect();
        for (k, o) in batch.step_features(&features, &observed).unwrap_or_else(|e| panic!("{e}")).iter().enumerate() {
            got[k].extend_from_slice(&o.pose);
        }
    }
    for k in 0..streams {
        let mut alone = Session::new(&model);
        let mut want = Vec::new();
        for f in 0..frames {
            if f == reset_at && k == which {
                alone.reset();
            }
            let (features, observed) = frame_inputs(&t, k * 50 + f);
            want.extend_from_slice(&alone.step_features(&features, observed, None).pose);
        }
        assert!(same_bits(&got[k], &want), "stream {k}");
    }
}
