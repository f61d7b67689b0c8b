//! Adam over one flat tensor of weights, with its moments in the
//! checkpoint, and the floating-point setting that keeps it fast.

use tch::nn;
use tch::{Device, Kind, Tensor};

use super::hyperparameters::Hyperparameters;

/// Adam (Kingma and Ba, ICLR 2015), written out because tch's optimiser
/// keeps its moment estimates out of reach, and a checkpoint must carry
/// them: `m ← β1 m + (1 − β1) g`, `v ← β2 v + (1 − β2) g²`,
/// `θ ← θ − lr · m̂ / (√v̂ + ε)` with the bias corrections `m̂ = m / (1 − β1^t)`,
/// `v̂ = v / (1 − β2^t)`. Gradients are first clipped together to a global
/// L2 norm.
///
/// All weights live in one flat tensor whose slices are the network's
/// variables, and each moment likewise: a step is a dozen tensor
/// operations however many layers there are. Variable by variable it was
/// about three hundred for this network, and libtorch's cost per
/// operation, not the arithmetic, was most of a learning step's time.
pub(super) struct Adam {
    /// `m_<name>` and `v_<name>` for every trainable variable, so that
    /// checkpoints name them per variable; slices of `m` and `v`.
    pub(super) moments: nn::VarStore,
    pub(super) steps: i64,
    /// The online variables' names, in the order of their slices.
    names: Vec<String>,
    pub(super) weights: Flat,
    m: Flat,
    v: Flat,
}

/// Tensors that are slices of one flat tensor, in order.
pub(super) struct Flat {
    flat: Tensor,
    slices: Vec<Tensor>,
}

impl Flat {
    /// Makes `tensors` slices of one new flat tensor, keeping their values.
    fn new(tensors: Vec<Tensor>, device: Device) -> Flat {
        let total: i64 = tensors.iter().map(|t| t.numel() as i64).sum();
        let mut flat = Flat { flat: Tensor::zeros([total], (Kind::Float, device)), slices: tensors };
        flat.bind();
        flat
    }

    fn bind(&mut self) {
        let mut offset = 0;
        tch::no_grad(|| {
            for tensor in &mut self.slices {
                let size = tensor.size();
                let count = tensor.numel() as i64;
                let mut slice = self.flat.narrow(0, offset, count);
                slice.copy_(&tensor.detach().reshape([count]));
                tensor.set_data(&slice.view(size.as_slice()));
                offset += count;
            }
        });
    }

    /// Whether every tensor is still its slice. tch's loads (checkpoints,
    /// warm starts) copy into variables in place, so they stay slices;
    /// this is checked rather than assumed, because a weight that left the
    /// flat storage would silently stop learning.
    pub(super) fn bound(&self) -> bool {
        let base = self.flat.data_ptr() as usize;
        let mut offset = 0;
        self.slices.iter().all(|tensor| {
            let bound = tensor.data_ptr() as usize == base + offset * std::mem::size_of::<f32>();
            offset += tensor.numel();
            bound
        })
    }

    /// Binds the slices again if anything replaced their storage.
    fn rebind_if_needed(&mut self) {
        if !self.bound() {
            self.bind();
        }
    }
}

pub(super) const ADAM_EPSILON: f64 = 1e-8;

impl Adam {
    pub(super) fn new(parameters: &nn::VarStore, device: Device) -> Adam {
        let mut variables: Vec<(String, Tensor)> = parameters.variables().into_iter().collect();
        variables.sort_by(|a, b| a.0.cmp(&b.0));
        let moments = nn::VarStore::new(device);
        let slots = |prefix: &str| -> Vec<Tensor> {
            variables
                .iter()
                .map(|(name, t)| {
                    moments.root().zeros_no_train(&format!("{prefix}_{}", name.replace('.', "_")), &t.size())
                })
                .collect()
        };
        let (m, v) = (Flat::new(slots("m"), device), Flat::new(slots("v"), device));
        let names = variables.iter().map(|(name, _)| name.clone()).collect();
        let weights = Flat::new(variables.into_iter().map(|(_, t)| t).collect(), device);
        Adam { moments, steps: 0, names, weights, m, v }
    }

    /// Zeroes the moments of the named variables: with no gradient their
    /// step is then exactly zero (frozen variables stay as they are).
    pub(super) fn forget(&mut self, names: &[String]) {
        self.m.rebind_if_needed();
        self.v.rebind_if_needed();
        tch::no_grad(|| {
            for (i, _) in self.names.iter().enumerate().filter(|(_, name)| names.contains(name)) {
                let _ = self.m.slices[i].zero_();
                let _ = self.v.slices[i].zero_();
            }
        });
    }

    /// One step down the gradient of `loss`, clipped to the global L2 norm
    /// `hp.grad_clip_norm` first. The gradients come straight from
    /// autograd rather than through each variable's `.grad`, so there is
    /// nothing to zero between steps.
    pub(super) fn step(&mut self, loss: &Tensor, hp: &Hyperparameters) {
        for flat in [&mut self.weights, &mut self.m, &mut self.v] {
            flat.rebind_if_needed();
        }
        self.steps += 1;
        let [beta1, beta2] = hp.adam_betas;
        let correction1 = 1.0 - beta1.powi(self.steps as i32);
        let correction2 = 1.0 - beta2.powi(self.steps as i32);
        let learning: Vec<&Tensor> = self.weights.slices.iter().filter(|w| w.requires_grad()).collect();
        let mut learnt = Tensor::run_backward(&[loss], &learning, false, false).into_iter();
        tch::no_grad(|| {
            // A frozen variable has no gradient: zeros in its slice.
            let gradients: Vec<Tensor> = self
                .weights
                .slices
                .iter()
                .map(|variable| match variable.requires_grad() {
                    true => learnt.next().expect("one gradient per learning variable").reshape([-1]),
                    false => Tensor::zeros([variable.numel() as i64], (Kind::Float, variable.device())),
                })
                .collect();
            let mut gradient = Tensor::cat(&gradients, 0);
            let norm = gradient.norm().double_value(&[]);
            if norm > hp.grad_clip_norm {
                let _ = gradient.g_mul_scalar_(hp.grad_clip_norm / (norm + 1e-6));
            }
            let _ = self.m.flat.lerp_(&gradient, 1.0 - beta1);
            let _ = self.v.flat.g_mul_scalar_(beta2).addcmul_(&gradient, &(&gradient * (1.0 - beta2)));
            let denominator = (&self.v.flat / correction2).sqrt_().g_add_scalar_(ADAM_EPSILON);
            let _ = self.weights.flat.addcdiv_(&(&self.m.flat * (-hp.learning_rate / correction1)), &denominator);
        });
    }
}

/// Sets the calling thread's SSE control register to flush subnormal
/// floats to zero (FTZ) and read them as zero (DAZ), as PyTorch's
/// `set_flush_denormal(True)` does; tch does not expose that call.
///
/// Why: Adam's second moment of a weight whose gradient stays 0 (a dead
/// ReLU) decays by β2 every step until it is subnormal, and x86 cores take
/// many times longer on subnormal operands. Measured on the paper's network
/// without this: 2976 updates took 29 s in the second January episode and
/// 103 s in the fifth, and `perf` put libtorch's element-wise mul, div and
/// add kernels (Adam's) at 39 % of samples against 15 % for the matrix
/// products; with it, the matrix products lead and the element-wise kernels
/// are under 10 %. The values lost are below 1.2e-38, far under anything
/// that moves a weight.
/// Threads libtorch starts later inherit the setting (POSIX threads take
/// their creator's floating-point environment).
///
/// `OCTOPUS_KEEP_SUBNORMALS=1` leaves the register alone, to measure the
/// difference (`cargo run --release --example learner_cost`).
pub fn flush_subnormals_to_zero() {
    static KEEP: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if *KEEP.get_or_init(|| std::env::var_os("OCTOPUS_KEEP_SUBNORMALS").is_some_and(|v| v == "1")) {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    #[allow(deprecated)] // _mm_setcsr: std has no other way to set FTZ/DAZ
    unsafe {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        const FLUSH_TO_ZERO: u32 = 1 << 15;
        const DENORMALS_ARE_ZERO: u32 = 1 << 6;
        _mm_setcsr(_mm_getcsr() | FLUSH_TO_ZERO | DENORMALS_ARE_ZERO);
    }
}
