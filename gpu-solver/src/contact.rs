//! Self-contact in the GPU's explicit step: bar-hinge's [`ExplicitContact`] scheme with the
//! barrier's forces and the displacement limits computed on the GPU, gather-only.
//!
//! The pairs (every vertex–triangle and edge–edge pair within `h` plus the margin) and each
//! node's list of its pair slots are found in compute shaders ([`crate::broad`]) or, with
//! [`PairSearch::Cpu`] (and by default on a software adapter), by bar-hinge's broad phase
//! on the CPU at positions read back and then uploaded: the same list either way. Each step
//! then runs `elements`,
//! `contact_pairs` (a thread per pair: closest features, distance, the barrier's gradient at
//! the step's start, written to its own four slots) and `nodes_contact` (a thread per node:
//! the step of `nodes`, plus its pairs' forces summed in the pairs' order, and its
//! displacement limited to 0.45 of its smallest gap and to [`ExplicitContact::step_cap`];
//! each workgroup's sum of the velocity its limits took is written after the pairs' slots)
//! and `contact_give_back` (each workgroup adds those sums up, all in the same fixed order,
//! and a thread per node adds `−Σ / n` to its velocity, and its motion over the step to its
//! position, unless a node is fixed: bar-hinge's `give_back_momentum`): no float atomics. The CPU solver re-measures only pairs that may have come within `h`; the
//! GPU measures every listed pair at every step, so its limits use exact distances.
//!
//! The CPU solver looks for pairs again before any step once a node has drifted by 3/8 of
//! the margin; the GPU looks between batches (`looks_at`: the largest drift and the largest
//! motion since the last look, two floats read back). So that the list stays complete however long
//! a batch is, a node never goes farther than [`ExplicitContact::drift_cap`] (half the
//! margin) from where it was when the pairs were found: a node at that bound waits for the
//! next look. Batches are sized from the fastest node's pace over the previous batch so that
//! this rarely happens: `0.8 × (drift_cap − drift) / pace` steps, between 1 and the solver's
//! batch ([`GpuSolver::set_batch`]), and [`FIRST_BATCH`] after a look with no pace yet.

use crate::broad::GpuBroad;
use crate::buffers::{bind_group, binding_cap, groups, pipeline, storage, to_gpu};
use crate::error::GpuError;
use crate::layout::*;
use crate::solver::GpuSolver;
use bar_hinge::contact::explicit::ExplicitContact;
use bar_hinge::contact::{Contact, ContactOptions, PairKind};
use bar_hinge::Csr;
use glam::Vec3;
use wgpu::util::DeviceExt;

/// Where the explicit contact's pair search runs. Both give the same list, in the same
/// order (`gpu_pair_search_lists_the_cpu_pairs`); only the time differs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PairSearch {
    /// On the GPU, unless the adapter is a software one (a CPU device such as Mesa's
    /// lavapipe, where bar-hinge's search on the same cores is several times faster:
    /// BENCHMARKS.md). The default.
    #[default]
    Auto,
    /// In compute shaders ([`crate::broad`]): only a few integers and the drift come back
    /// to the CPU.
    Gpu,
    /// bar-hinge's broad phase on the CPU, at positions read back when a search is due.
    Cpu,
}

/// Steps in the first batch after contact is turned on or the state is written.
pub const FIRST_BATCH: u64 = 16;

/// The GPU side of contact.
pub(crate) struct GpuContact {
    /// bar-hinge's explicit contact: the barrier and margins, and the pair list where the
    /// search ran on the CPU.
    pub(crate) cpu: ExplicitContact,
    kernels: Kernels,
    /// The pair search on the GPU, its lists and the anchor.
    broad: GpuBroad,
    lists: Lists,
    /// Steps since the last look (0: no pace known).
    since: u64,
    /// Whether the last search ran on the CPU.
    on_cpu: bool,
}

/// What stays while the pair list changes: the uniform block and the pipelines.
struct Kernels {
    uniform: wgpu::Buffer,
    pairs: wgpu::ComputePipeline,
    nodes: wgpu::ComputePipeline,
    give_back: wgpu::ComputePipeline,
}

/// The buffers that follow the pair list, and the bind groups over them.
struct Lists {
    n_pairs: u32,
    pairs_bind: wgpu::BindGroup,
    nodes_bind: wgpu::BindGroup,
    give_back_bind: wgpu::BindGroup,
}

impl GpuContact {
    /// The uniform block for `cpu`'s barrier and `n_pairs` pairs, on a model of `nodes`
    /// nodes.
    fn params(cpu: &ExplicitContact, n_pairs: u32, nodes: usize) -> GpuContactParams {
        let (gx, gy) = groups(nodes as u32);
        let b = cpu.contact.barrier;
        GpuContactParams {
            thickness: b.thickness as f32,
            core: b.core() as f32,
            stiffness: b.stiffness as f32,
            step_cap: cpu.step_cap() as f32,
            drift_cap: cpu.drift_cap() as f32,
            n_pairs,
            lost_at: 4 * n_pairs,
            n_groups: gx * gy,
        }
    }
}

impl GpuSolver {
    /// Turns self-contact on (bar-hinge's [`bar_hinge::contact`] model, the CPU solver's
    /// explicit scheme: see this module's doc) or off (`None`: the steps are exactly the
    /// contact-free ones again). The device must allow 10 storage buffers per shader stage
    /// ([`GpuError::Unsupported`] otherwise; Vulkan, Metal and D3D12 adapters do).
    pub fn set_contact(&mut self, options: Option<ContactOptions>) -> Result<(), GpuError> {
        let Some(o) = options else {
            self.contact = None;
            return Ok(());
        };
        let have = self.device.limits().max_storage_buffers_per_shader_stage;
        if have < 10 {
            return Err(GpuError::Unsupported(format!(
                "the device allows {have} storage buffers per shader stage and contact needs 10: open it with the adapter's limits (GpuContext does), or fold with contact on the CPU solver"
            )));
        }
        let b = Contact::barrier_of(&o, self.params.fold_stiffness as f64);
        let mut cpu = ExplicitContact::new(Contact::new(&self.model, b));
        let uniform = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("contact"),
                contents: bytemuck::bytes_of(&GpuContact::params(&cpu, 0, self.model.nodes())),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
        let kernels = Kernels {
            uniform,
            pairs: pipeline(&self.device, &self.module, "contact_pairs"),
            nodes: pipeline(&self.device, &self.module, "nodes_contact"),
            give_back: pipeline(&self.device, &self.module, "contact_give_back"),
        };
        let mut broad = GpuBroad::new(
            &self.device,
            &self.queue,
            &self.model,
            &self.packed.node_at,
            &self.pos,
            cpu.search_reach(),
            b.thickness,
        );
        // The first pairs, at the positions now.
        let (lists, on_cpu) = self.search(&mut cpu, &kernels, &mut broad)?;
        self.contact = Some(GpuContact {
            cpu,
            kernels,
            broad,
            lists,
            since: 0,
            on_cpu,
        });
        Ok(())
    }

    /// Builder form of [`Self::set_contact`].
    pub fn with_contact(mut self, options: Option<ContactOptions>) -> Result<Self, GpuError> {
        self.set_contact(options)?;
        Ok(self)
    }

    /// The contact state (barrier, margins; its pair list and searches are the CPU search's,
    /// empty while the pairs are found on the GPU: [`Self::contact_pairs`] reads back the
    /// list in use), when contact is on.
    pub fn contact(&self) -> Option<&ExplicitContact> {
        self.contact.as_ref().map(|c| &c.cpu)
    }

    /// κ follows `k_fold` (bar-hinge's `ContactOptions::stiffness`), as on the CPU.
    pub(crate) fn contact_follow_params(&mut self, old_fold: f64) {
        let new_fold = self.params.fold_stiffness as f64;
        if let Some(c) = &mut self.contact {
            c.cpu
                .contact
                .barrier
                .follow_fold_stiffness(old_fold, new_fold);
            self.queue.write_buffer(
                &c.kernels.uniform,
                0,
                bytemuck::bytes_of(&GpuContact::params(
                    &c.cpu,
                    c.lists.n_pairs,
                    self.model.nodes(),
                )),
            );
        }
    }

    /// Forget the pace after a written state (the next batch is [`FIRST_BATCH`]).
    pub(crate) fn contact_state_written(&mut self) {
        if let Some(c) = &mut self.contact {
            c.since = 0;
        }
    }

    /// The pairs listed now (model node indices), read back from the GPU.
    pub fn contact_pairs(&self) -> Result<Vec<bar_hinge::contact::Pair>, GpuError> {
        let Some(c) = &self.contact else {
            return Ok(Vec::new());
        };
        if c.on_cpu {
            return Ok(c.cpu.pairs().to_vec());
        }
        let of = &self.packed.node_of;
        Ok(c.broad
            .read_pairs()?
            .iter()
            .map(|p| bar_hinge::contact::Pair {
                kind: if p.kind == VERTEX_FACE {
                    PairKind::VertexFace
                } else {
                    PairKind::EdgeEdge
                },
                nodes: p.nodes.map(|i| of[i as usize]),
                eps: p.eps as f64,
            })
            .collect())
    }

    /// Finds the contact pairs at the positions now (the solver does so between batches when
    /// they are due) and returns how many are listed; 0 with contact off.
    pub fn find_contact_pairs(&mut self) -> Result<usize, GpuError> {
        let Some(mut c) = self.contact.take() else {
            return Ok(0);
        };
        let found = self.search_again(&mut c);
        let n = c.lists.n_pairs as usize;
        self.contact = Some(c);
        found.map(|_| n)
    }

    /// Where contact's pair search runs from now on (default [`PairSearch::Auto`]).
    pub fn set_pair_search(&mut self, search: PairSearch) {
        self.pair_search = search;
    }

    /// Builder form of [`Self::set_pair_search`].
    pub fn with_pair_search(mut self, search: PairSearch) -> Self {
        self.set_pair_search(search);
        self
    }

    /// Whether the pair search runs on the GPU now.
    pub fn pair_search_on_gpu(&self) -> bool {
        match self.pair_search {
            PairSearch::Gpu => true,
            PairSearch::Cpu => false,
            PairSearch::Auto => self.device.adapter_info().device_type != wgpu::DeviceType::Cpu,
        }
    }

    /// Pair searches so far: on the GPU, and on the CPU.
    pub fn contact_searches(&self) -> (u64, u64) {
        self.contact
            .as_ref()
            .map_or((0, 0), |c| (c.broad.searches, c.cpu.searches))
    }

    /// Finds the pairs at the positions now: on the GPU (unless [`PairSearch`] says the
    /// CPU), or on the CPU where a primitive spans too many of the grid's cells or the grid
    /// does not fit the device. Returns the bind groups over the new lists and whether the
    /// CPU searched.
    fn search(
        &self,
        cpu: &mut ExplicitContact,
        k: &Kernels,
        broad: &mut GpuBroad,
    ) -> Result<(Lists, bool), GpuError> {
        let found = if self.pair_search_on_gpu() {
            broad.search()?
        } else {
            None
        };
        Ok(match found {
            Some(n_pairs) => (
                self.bind_lists(
                    k,
                    cpu,
                    n_pairs,
                    &broad.out_pairs.buf,
                    &broad.node_slots,
                    &broad.items.buf,
                    &broad.anchor,
                )?,
                false,
            ),
            None => {
                cpu.search_at(&self.read_nodes(&self.pos)?);
                (self.upload_pairs(cpu, k, &broad.anchor)?, true)
            }
        })
    }

    /// [`Self::search`] for contact that is on: its lists replaced (kept on an error).
    fn search_again(&self, c: &mut GpuContact) -> Result<(), GpuError> {
        (c.lists, c.on_cpu) = self.search(&mut c.cpu, &c.kernels, &mut c.broad)?;
        Ok(())
    }

    /// Uploads the pair list of `cpu` (GPU order) with each node's pair slots and its anchor
    /// (into `anchor`), and builds the bind groups over them.
    fn upload_pairs(
        &self,
        cpu: &ExplicitContact,
        k: &Kernels,
        anchor: &wgpu::Buffer,
    ) -> Result<Lists, GpuError> {
        lists_fit(&self.device, cpu.pairs().len() as u64, self.model.nodes())?;
        let at = &self.packed.node_at;
        let pairs: Vec<GpuContactPair> = cpu
            .pairs()
            .iter()
            .map(|p| GpuContactPair {
                nodes: p.nodes.map(|i| at[i as usize]),
                kind: match p.kind {
                    PairKind::VertexFace => VERTEX_FACE,
                    PairKind::EdgeEdge => EDGE_EDGE,
                },
                eps: p.eps as f32,
                _pad0: 0,
                _pad1: 0,
            })
            .collect();
        // Each node's slots `4 × pair + a`, in the pairs' order.
        let slots: Vec<(u32, u32)> = pairs
            .iter()
            .enumerate()
            .flat_map(|(j, p)| (0..4).map(move |a| (p.nodes[a], 4 * j as u32 + a as u32)))
            .collect();
        let lists = Csr::build(self.model.nodes(), &slots);
        let none = wgpu::BufferUsages::empty();
        let d = &self.device;
        // (With no pair, one zeroed pair fills the binding; n_pairs stays 0.)
        let one = [GpuContactPair::default()];
        let listed = if pairs.is_empty() {
            &one[..]
        } else {
            &pairs[..]
        };
        let pair_buf = storage(d, "pairs", bytemuck::cast_slice(listed), none);
        let offsets = storage(
            d,
            "contact_offsets",
            bytemuck::cast_slice(&lists.offsets),
            none,
        );
        let items = storage(d, "contact_items", bytemuck::cast_slice(&lists.items), none);
        let at: Vec<Vec3> = cpu
            .anchor()
            .iter()
            .map(|a| glam::DVec3::from(*a).as_vec3())
            .collect();
        if at.len() == self.model.nodes() {
            let at = crate::buffers::vec4s(&to_gpu(&at, &self.packed.node_of));
            self.queue
                .write_buffer(anchor, 0, bytemuck::cast_slice(&at));
        }
        self.bind_lists(
            k,
            cpu,
            pairs.len() as u32,
            &pair_buf,
            &offsets,
            &items,
            anchor,
        )
    }

    /// The contact kernels' bind groups over a pair list (`n_pairs` pairs in `pairs`, node
    /// `i`'s slots `items[offsets[i]..offsets[i + 1]]`) and `anchor`, a new `pair_force`
    /// for them, and the uniform block for that many pairs.
    #[allow(clippy::too_many_arguments)]
    fn bind_lists(
        &self,
        k: &Kernels,
        cpu: &ExplicitContact,
        n_pairs: u32,
        pair_buf: &wgpu::Buffer,
        offsets: &wgpu::Buffer,
        items: &wgpu::Buffer,
        anchor: &wgpu::Buffer,
    ) -> Result<Lists, GpuError> {
        lists_fit(&self.device, n_pairs as u64, self.model.nodes())?;
        let d = &self.device;
        let none = wgpu::BufferUsages::empty();
        // The pairs' four slots each, then one momentum sum per node workgroup.
        let params = GpuContact::params(cpu, n_pairs, self.model.nodes());
        let force = storage(
            d,
            "pair_force",
            bytemuck::cast_slice(&vec![
                [0f32; 4];
                (params.lost_at + params.n_groups) as usize
            ]),
            none,
        );
        self.queue
            .write_buffer(&k.uniform, 0, bytemuck::bytes_of(&params));
        let pairs_bind = bind_group(
            d,
            "contact_pairs",
            &k.pairs,
            &[
                (binding::POS, &self.pos),
                (binding::CONTACT, &k.uniform),
                (binding::PAIRS, pair_buf),
                (binding::PAIR_FORCE, &force),
            ],
        );
        let nodes_bind = bind_group(
            d,
            "nodes_contact",
            &k.nodes,
            &[
                (binding::PARAMS, &self.uniform),
                (binding::POS, &self.pos),
                (binding::VEL, &self.vel),
                (binding::ELEM_FORCE, &self.elem_force),
                (binding::NODE_RANGE, &self.node_range),
                (binding::NODE_ITEMS, &self.node_items),
                (binding::CREASE_FORCE, &self.crease_force),
                (binding::CONTACT, &k.uniform),
                (binding::PAIR_FORCE, &force),
                (binding::CONTACT_OFFSETS, offsets),
                (binding::CONTACT_ITEMS, items),
                (binding::ANCHOR, anchor),
            ],
        );
        let give_back_bind = bind_group(
            d,
            "contact_give_back",
            &k.give_back,
            &[
                (binding::PARAMS, &self.uniform),
                (binding::POS, &self.pos),
                (binding::VEL, &self.vel),
                (binding::CONTACT, &k.uniform),
                (binding::PAIR_FORCE, &force),
            ],
        );
        Ok(Lists {
            n_pairs,
            pairs_bind,
            nodes_bind,
            give_back_bind,
        })
    }

    /// Records one step with contact (`elements`, `contact_pairs`, `nodes_contact`,
    /// `contact_give_back`) and
    /// returns true, or records nothing and returns false where contact is off.
    pub(crate) fn encode_contact_step(&self, pass: &mut wgpu::ComputePass<'_>) -> bool {
        let Some(c) = &self.contact else {
            return false;
        };
        let (k, l) = (&c.kernels, &c.lists);
        let (ex, ey) = self.element_groups();
        pass.set_pipeline(&self.elements.0);
        pass.set_bind_group(0, &self.elements.1, &[]);
        pass.dispatch_workgroups(ex, ey, 1);
        if l.n_pairs > 0 {
            let (px, py) = groups(l.n_pairs);
            pass.set_pipeline(&k.pairs);
            pass.set_bind_group(0, &l.pairs_bind, &[]);
            pass.dispatch_workgroups(px, py, 1);
        }
        let (nx, ny) = groups(self.model.nodes() as u32);
        pass.set_pipeline(&k.nodes);
        pass.set_bind_group(0, &l.nodes_bind, &[]);
        pass.dispatch_workgroups(nx, ny, 1);
        pass.set_pipeline(&k.give_back);
        pass.set_bind_group(0, &l.give_back_bind, &[]);
        pass.dispatch_workgroups(nx, ny, 1);
        true
    }

    /// `n` steps with contact: a look at the positions before each batch (the pairs found
    /// again when due), batches sized as the module doc says.
    pub(crate) fn advance_contact(&mut self, n: u64) -> Result<(), GpuError> {
        let mut left = n;
        while left > 0 {
            let mut c = self.contact.take().expect("contact is on");
            let looked = c.broad.looks();
            let (mut drift, moved) = match looked {
                Ok(v) => v,
                Err(e) => {
                    self.contact = Some(c);
                    return Err(e);
                }
            };
            let pace = (c.since > 0).then(|| moved / c.since as f64);
            if drift > c.cpu.refresh_drift() {
                let found = self.search_again(&mut c);
                if let Err(e) = found {
                    self.contact = Some(c);
                    return Err(e);
                }
                drift = 0.0;
            }
            let room = (c.cpu.drift_cap() - drift).max(0.0);
            let k = match pace {
                Some(p) if p > 0.0 => ((0.8 * room / p).floor() as u64).clamp(1, self.batch),
                Some(_) => self.batch,
                None => FIRST_BATCH.min(self.batch),
            }
            .min(left);
            c.since = k;
            self.contact = Some(c);
            self.submit_steps(k);
            left -= k;
        }
        Ok(())
    }
}

/// Whether `n_pairs` pairs on a model of `nodes` nodes fit the device's storage bindings
/// (the pairs, 32 bytes each, and their force slots, 64, with the momentum sums after
/// them): [`GpuError::TooLarge`] with the reason where not.
pub(crate) fn lists_fit(device: &wgpu::Device, n_pairs: u64, nodes: usize) -> Result<(), GpuError> {
    let cap = binding_cap(&device.limits());
    let (gx, gy) = groups(nodes as u32);
    let bytes = 64 * n_pairs + 16 * (gx * gy) as u64;
    if bytes > cap {
        return Err(GpuError::TooLarge(format!(
            "contact lists {n_pairs} pairs within the search reach, whose forces take {bytes} bytes, over the device's limit of {cap} bytes for one storage buffer (fold with a smaller --thickness, or with contact on the CPU solver)"
        )));
    }
    Ok(())
}
