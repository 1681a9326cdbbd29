//! [`Prepared`]: a scene on the GPU, created from its plan — uniform buffers, the uploader's
//! meshes and textures, descriptor sets — and, per frame slot, the uniforms and cull
//! decisions of the frame written last. Its invariant: a slot's uniforms and culls are
//! written together, from one scene that matches the one planned.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use ash::vk;
use glam::DMat4;

use super::cache::PipelineCache;
use super::cull::{self, MeshFacts};
use super::plan::{DrawItem, Plan, JOINT_BLOCK, MORPH_BLOCK};
use super::program::{DrawUniforms, MeshPipeline, PassKey, PipelineKind};
use super::upload::{MeshBuffers, Uploaded, Uploader};
use super::{CullChoice, FRAMES_IN_FLIGHT};
use crate::scene::Scene;
use crate::vk::{
    self as gpu, Buffer, BufferDesc, DescriptorPool, Device, Framebuffer, Image, ImageDesc, MemoryUse, RecordedDraw,
    ShadowDraw, ShadowRecording,
};
use crate::{Error, Result};

/// A scene uploaded to the GPU, ready to be drawn any number of times.
pub struct Prepared {
    draws: Vec<DrawItem>,
    /// Per object: what its mesh's closure and bounds allow (`None`: never culled).
    facts: Vec<Option<MeshFacts>>,
    /// Per frame-in-flight slot, per object: the faces its frame culls, and why.
    culls: [Vec<CullChoice>; FRAMES_IN_FLIGHT],
    /// Per frame-in-flight slot: whether its frame's camera is orthographic.
    orthographic: [bool; FRAMES_IN_FLIGHT],
    /// Per frame-in-flight slot: its blended objects in drawing order ([`Scene::blend_order`]).
    blend_order: [Vec<usize>; FRAMES_IN_FLIGHT],
    /// Vertices uploaded for mesh draws (not silhouettes).
    mesh_vertices: usize,
    meshes: Vec<MeshBuffers>,
    /// Per object: per frame-in-flight slot, its plain descriptor set and its mesh's (with its
    /// textures, see `PipelineKind::layout`); and its dynamic uniform offset.
    sets: Vec<([[vk::DescriptorSet; 2]; FRAMES_IN_FLIGHT], u32)>,
    /// Per frame-in-flight slot, the uniform blocks its frames read through the sets: one
    /// buffer a slot, so writing one slot's never waits for the other slot's frame.
    uniforms: [Buffer; FRAMES_IN_FLIGHT],
    /// Bytes between consecutive objects' uniform blocks.
    uniform_stride: u64,
    /// Per frame-in-flight slot, the skinned objects' joint matrices (none unskinned).
    joints: Vec<Buffer>,
    /// Per object: its block in `joints` (see `Plan::joint_slots`).
    joint_slots: Vec<Option<u32>>,
    /// Per frame-in-flight slot, the morphed objects' weights (none unmorphed).
    morphs: Vec<Buffer>,
    /// Per object: its block in `morphs` (see `Plan::morph_slots`).
    morph_slots: Vec<Option<u32>>,
    _textures: Vec<Image>,
    /// The shadow pass's atlases and views, where the scene has shadows.
    shadows: Option<PreparedShadows>,
    // Frees the sets.
    _pool: DescriptorPool,
    extent: vk::Extent2D,
    pass: PassKey,
    clear: [f32; 4],
    triangles: usize,
    uploaded_bytes: u64,
    /// Whether its meshes went to device-local memory through a staging buffer.
    staged: bool,
}

/// A shadowed scene's per-slot atlas, its framebuffer, the light views' block and the set
/// binding both, and what the slot's frame draws into each view.
struct PreparedShadows {
    plan: super::plan::ShadowPlan,
    // Field order is drop order: the framebuffers before their atlases.
    framebuffers: Vec<Framebuffer>,
    atlases: Vec<Image>,
    uniforms: Vec<Buffer>,
    sets: Vec<vk::DescriptorSet>,
    /// Per slot, per view: its tile and per casting draw its object → clip matrix.
    views: [Vec<(vk::Rect2D, Vec<[f32; 16]>)>; FRAMES_IN_FLIGHT],
    /// Per slot, whether its atlas must be drawn again: it is not yet, or the views or the
    /// casters have moved since (meshes and the pass do not change after `prepare`). A static
    /// scene under a fixed light, its camera moving, keeps its maps.
    redraw: [AtomicBool; FRAMES_IN_FLIGHT],
}

impl Drop for Prepared {
    fn drop(&mut self) {
        // Every frame of this scene reads a uniform buffer: once they are idle, nothing
        // pending uses its descriptor sets, textures or meshes either.
        for u in &self.uniforms {
            let _ = u.wait_idle();
        }
    }
}

impl Prepared {
    /// Bytes copied into GPU buffers and images for this scene.
    pub fn uploaded_bytes(&self) -> u64 {
        self.uploaded_bytes
    }

    /// Triangles drawn per frame.
    pub fn triangles(&self) -> usize {
        self.triangles
    }

    /// Vertices in the scene's mesh buffers (silhouette lines not counted).
    pub fn mesh_vertices(&self) -> usize {
        self.mesh_vertices
    }

    /// Whether its meshes were copied into device-local memory through a staging buffer (on a
    /// device whose memory the host cannot map at full size, or as asked), rather than
    /// written in place.
    pub fn staged(&self) -> bool {
        self.staged
    }

    /// Whether its frames are read from the colour image in place (see [`Readback`]).
    pub fn reads_in_place(&self) -> bool {
        self.pass.host_read
    }

    /// Per object: what the last frame written culled, and why.
    pub fn culling(&self) -> &[CullChoice] {
        &self.culls[0]
    }

    /// Creates what `plan` lists beyond its pipelines (built beforehand in `cache`): the
    /// uniform buffers, the uploader's meshes and textures, the descriptor sets; and writes
    /// every slot's uniforms for the plan's scene.
    pub(super) fn create(
        device: &Arc<Device>,
        cache: &mut PipelineCache,
        uploader: &mut Uploader,
        plan: &Plan,
    ) -> Result<Prepared> {
        let n = plan.scene.objects.len();
        let uniform_buffer = |slot: usize| {
            Buffer::new(
                device,
                &BufferDesc {
                    name: if slot == 0 {
                        "draw uniforms 0"
                    } else {
                        "draw uniforms 1"
                    },
                    size: plan.uniform_stride * n as u64,
                    usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                    memory: MemoryUse::Upload,
                },
            )
        };
        let uniforms: [Buffer; FRAMES_IN_FLIGHT] = [uniform_buffer(0)?, uniform_buffer(1)?];
        // A buffer a frame slot of `count` blocks, none where there are none.
        let blocks = |count: usize, block: u64, names: [&'static str; 2]| -> Result<Vec<Buffer>> {
            (0..FRAMES_IN_FLIGHT)
                .filter(|_| count > 0)
                .map(|slot| {
                    let desc = BufferDesc {
                        name: names[slot],
                        size: block * count as u64,
                        usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                        memory: MemoryUse::Upload,
                    };
                    Buffer::new(device, &desc)
                })
                .collect()
        };
        let skinned = plan.joint_slots.iter().flatten().count();
        let joints = blocks(skinned, JOINT_BLOCK, ["joint matrices 0", "joint matrices 1"])?;
        let morphed = plan.morph_slots.iter().flatten().count();
        let morphs = blocks(morphed, MORPH_BLOCK, ["morph weights 0", "morph weights 1"])?;
        let Uploaded {
            meshes,
            textures,
            texels,
        } = uploader.upload(device, plan)?;
        let pool = descriptor_pool(device, plan)?;
        let shadows = match &plan.shadows {
            Some(s) => Some(PreparedShadows::create(device, cache, &pool, s)?),
            None => None,
        };
        let mut sets = Vec::with_capacity(n);
        for (k, bound) in plan.object_textures.iter().enumerate() {
            let mut slots = [[vk::DescriptorSet::null(); 2]; FRAMES_IN_FLIGHT];
            for (slot, u) in uniforms.iter().enumerate() {
                let bound = bound.map(|t| t.map(|t| (&textures[t], &plan.textures[t].sampler)));
                let joints = plan.joint_slots[k].map(|j| (&joints[slot], JOINT_BLOCK * j as u64));
                let weights = plan.morph_slots[k].map(|j| (&morphs[slot], MORPH_BLOCK * j as u64));
                slots[slot] = object_sets(device, cache, &pool, u, bound, [joints, weights])?;
            }
            sets.push((slots, (plan.uniform_stride * k as u64) as u32));
        }
        // What was created, counted apart from the plan's figures so that a test can compare
        // the two: the buffers' sizes and the texels copied.
        let shadow_buffers = shadows.iter().flat_map(|s| &s.uniforms);
        let buffers = (uniforms.iter())
            .chain(&joints)
            .chain(&morphs)
            .chain(shadow_buffers)
            .chain(
                meshes
                    .iter()
                    .flat_map(|m| std::iter::once(&m.vertices).chain(&m.indices)),
            );
        let atlas_bytes = plan.shadows.as_ref().map_or(0, |s| {
            let (w, h) = s.atlas();
            FRAMES_IN_FLIGHT as u64 * w as u64 * h as u64 * 4
        });
        let uploaded_bytes = buffers.map(Buffer::size).sum::<u64>() + texels + atlas_bytes;
        let bg = plan.scene.background;
        let (w, h) = plan.scene.size;
        let mut prepared = Prepared {
            draws: plan.draws.clone(),
            facts: plan.facts.clone(),
            culls: std::array::from_fn(|_| Vec::new()),
            orthographic: [false; FRAMES_IN_FLIGHT],
            blend_order: std::array::from_fn(|_| Vec::new()),
            mesh_vertices: plan.meshes.iter().map(|m| m.mesh_vertices).sum(),
            meshes,
            sets,
            uniforms,
            uniform_stride: plan.uniform_stride,
            joints,
            joint_slots: plan.joint_slots.clone(),
            morphs,
            morph_slots: plan.morph_slots.clone(),
            _textures: textures,
            shadows,
            _pool: pool,
            extent: vk::Extent2D { width: w, height: h },
            pass: plan.pass,
            clear: [bg[0], bg[1], bg[2], 1.0],
            triangles: plan.scene.triangle_count(),
            uploaded_bytes,
            staged: plan.staged,
        };
        for slot in 0..FRAMES_IN_FLIGHT {
            prepared.write_uniforms(slot, &plan.scene)?;
        }
        Ok(prepared)
    }

    /// What a new `scene` for this one must keep to be drawn with it: valid numbers, the same
    /// objects (skinned where they were) and the same output size. The vertices are this one's, checked when it was
    /// prepared.
    pub(super) fn check_update(&self, scene: &Scene) -> Result<()> {
        scene.validate_with(false)?;
        let skins_kept = (scene.objects.iter().zip(self.joint_slots.iter().zip(&self.morph_slots)))
            .all(|(o, (j, m))| o.skinned() == j.is_some() && o.morphed() == m.is_some());
        let shadows_kept = match &self.shadows {
            // The same maps and filter (the atlas and the pipelines are theirs), and views.
            Some(s) => {
                scene.shadows == Some(s.plan.settings)
                    && super::shadow::frame(s.plan.grid, s.plan.views, scene).is_some()
            }
            None => scene.shadows.is_none(),
        };
        if scene.objects.len() != self.sets.len()
            || (scene.size.0, scene.size.1) != (self.extent.width, self.extent.height)
            || !skins_kept
            || !shadows_kept
        {
            return Err(Error::Scene {
                path: None,
                message:
                    "update: the scene differs from the one prepared (objects, skins, shadows or size); prepare it \
                          instead"
                        .into(),
            });
        }
        Ok(())
    }

    /// Writes slot `slot`'s uniform blocks from `scene` (checked), and decides for its camera
    /// what each object's frame culls. The slot must be idle.
    pub(super) fn write_uniforms(&mut self, slot: usize, scene: &Scene) -> Result<()> {
        let aspect = scene.aspect();
        self.orthographic[slot] = scene.camera.ortho.is_some();
        self.blend_order[slot] = scene.blend_order();
        self.culls[slot].clear();
        for (k, object) in scene.objects.iter().enumerate() {
            let u = DrawUniforms::new(scene, object, k)?;
            self.uniforms[slot].write(self.uniform_stride * k as u64, bytemuck::bytes_of(&u))?;
            if let (Some(j), Some(skin)) = (self.joint_slots[k], &object.skin) {
                // Camera-relative in f64, the object's transform folded in, then f32.
                let model = DMat4::from_translation(-scene.camera.eye) * object.transform;
                let matrices: Vec<[f32; 16]> = (skin.matrices.iter())
                    .map(|m| (model * *m).as_mat4().to_cols_array())
                    .collect();
                self.joints[slot].write(JOINT_BLOCK * j as u64, bytemuck::cast_slice(&matrices))?;
            }
            if let (Some(j), Some(weights)) = (self.morph_slots[k], &object.morph) {
                self.morphs[slot].write(MORPH_BLOCK * j as u64, bytemuck::cast_slice(weights))?;
            }
            let choice = cull::choose(object, self.facts[k].as_ref(), &scene.camera, aspect);
            self.culls[slot].push(choice);
        }
        if let Some(s) = &mut self.shadows {
            let frame = super::shadow::frame(s.plan.grid, s.plan.views, scene).ok_or_else(|| Error::Scene {
                path: None,
                message: "the shadowed lights differ from the ones prepared; prepare the scene instead".into(),
            })?;
            s.uniforms[slot].write(0, bytemuck::bytes_of(&frame.uniforms))?;
            let views: Vec<(vk::Rect2D, Vec<[f32; 16]>)> = (frame.views.into_iter())
                .map(|(tile, view_proj)| {
                    let casters = (s.plan.casters.iter())
                        .map(|&d| {
                            (view_proj * scene.objects[self.draws[d].object].transform)
                                .as_mat4()
                                .to_cols_array()
                        })
                        .collect();
                    (tile, casters)
                })
                .collect();
            if views != s.views[slot] {
                s.redraw[slot].store(true, Ordering::Release);
                s.views[slot] = views;
            }
        }
        Ok(())
    }

    /// Slot `slot`'s shadow pass, where the scene has shadows: the casters' draws into each
    /// light view, their pipelines from `cache` (built beforehand).
    pub(super) fn shadow_recording<'a>(
        &'a self,
        slot: usize,
        cache: &'a PipelineCache,
    ) -> Result<Option<ShadowRecording<'a>>> {
        let Some(s) = &self.shadows else { return Ok(None) };
        let objects = cache.shadow()?;
        let redraw = s.redraw[slot].load(Ordering::Acquire);
        let mut views = Vec::with_capacity(s.views[slot].len());
        for (tile, matrices) in s.views[slot].iter().filter(|_| redraw) {
            let mut draws = Vec::with_capacity(matrices.len());
            for (&d, matrix) in s.plan.casters.iter().zip(matrices) {
                let item = &self.draws[d];
                let m = &self.meshes[item.mesh];
                let PipelineKind::Mesh(mesh) = item.kind else { continue };
                let kind = PipelineKind::Shadow {
                    stride: mesh.format.layout().stride,
                };
                let (Some(pipeline), Some(indices)) = (cache.pipeline(kind, self.pass), m.indices.as_ref()) else {
                    return Err(Error::Internal("a shadow pipeline not built".into()));
                };
                draws.push(ShadowDraw {
                    pipeline,
                    layout: &objects.layout,
                    matrix: *matrix,
                    vertices: &m.vertices,
                    indices,
                    count: m.count,
                });
            }
            views.push((*tile, draws));
        }
        let (w, h) = s.plan.atlas();
        Ok(Some(ShadowRecording {
            render_pass: &objects.pass,
            framebuffer: &s.framebuffers[slot],
            atlas: &s.atlases[slot],
            uniforms: &s.uniforms[slot],
            extent: vk::Extent2D { width: w, height: h },
            views,
            redraw,
        }))
    }

    /// Slot `slot`'s atlas now holds its views (its frame, which drew them, was submitted).
    pub(super) fn shadows_drawn(&self, slot: usize) {
        if let Some(s) = &self.shadows {
            s.redraw[slot].store(false, Ordering::Release);
        }
    }

    /// The shadow pipelines slot frames draw with (none without shadows).
    pub(super) fn shadow_pipelines(&self) -> Vec<PipelineKind> {
        let Some(s) = &self.shadows else { return Vec::new() };
        let mut kinds: Vec<PipelineKind> = (s.plan.casters.iter())
            .filter_map(|&d| match self.draws[d].kind {
                PipelineKind::Mesh(m) => Some(PipelineKind::Shadow {
                    stride: m.format.layout().stride,
                }),
                _ => None,
            })
            .collect();
        kinds.dedup();
        kinds
    }

    /// The pipeline of draw `d` in slot `slot`'s frame: its prepared kind with the slot's
    /// cull decision and projection.
    fn kind_in(&self, slot: usize, d: &DrawItem) -> PipelineKind {
        match d.kind {
            PipelineKind::Mesh(m) => PipelineKind::Mesh(MeshPipeline {
                cull: self.culls[slot][d.object].cull,
                orthographic: self.orthographic[slot],
                ..m
            }),
            k => k,
        }
    }

    /// The pipelines slot `slot`'s frame draws with, one per draw.
    pub(super) fn frame_pipelines(&self, slot: usize) -> impl Iterator<Item = PipelineKind> + '_ {
        self.draws.iter().map(move |d| self.kind_in(slot, d))
    }

    /// Slot `slot`'s draws in the order they are recorded: the opaque surfaces as planned,
    /// then the blended ones back to front for the slot's camera, then the silhouettes.
    fn frame_order(&self, slot: usize) -> Vec<&DrawItem> {
        let blended = |d: &&DrawItem| matches!(d.kind, PipelineKind::Mesh(m) if m.blend);
        let surface = |d: &&DrawItem| matches!(d.kind, PipelineKind::Mesh(_));
        let mut order: Vec<&DrawItem> = self.draws.iter().filter(|d| surface(d) && !blended(d)).collect();
        for &k in &self.blend_order[slot] {
            order.extend(self.draws.iter().filter(|d| blended(d) && d.object == k));
        }
        // Any the slot's scene no longer calls blended, after them in plan order (never dropped).
        let sorted = &self.blend_order[slot];
        order.extend(self.draws.iter().filter(|d| blended(d) && !sorted.contains(&d.object)));
        order.extend(self.draws.iter().filter(|d| !surface(d)));
        order
    }

    /// Slot `slot`'s draws in `pass_key`, their pipelines from `cache` (built beforehand).
    pub(super) fn recorded_draws<'a>(
        &'a self,
        slot: usize,
        pass_key: PassKey,
        cache: &'a PipelineCache,
    ) -> Result<Vec<RecordedDraw<'a>>> {
        let draw = |d: &DrawItem| -> Result<RecordedDraw<'a>> {
            let kind = self.kind_in(slot, d);
            let pipeline = (cache.pipeline(kind, pass_key))
                .ok_or(Error::Internal("a scene prepared by another renderer".into()))?;
            let (sets, uniform_offset) = self.sets[d.object];
            let m = &self.meshes[d.mesh];
            Ok(RecordedDraw {
                pipeline,
                layout: cache.pipeline_layout(d.kind.layout())?,
                set: sets[slot][(d.kind.layout() & OBJECT_SET != 0) as usize],
                uniform_offset,
                vertices: &m.vertices,
                indices: m.indices.as_ref(),
                count: m.count,
                line_width: d.line_width,
                shadow_set: match (kind, &self.shadows) {
                    (PipelineKind::Mesh(MeshPipeline { shadow_taps: 1.., .. }), Some(s)) => Some(s.sets[slot]),
                    _ => None,
                },
            })
        };
        self.frame_order(slot).into_iter().map(draw).collect()
    }

    /// The output size.
    pub(super) fn extent(&self) -> vk::Extent2D {
        self.extent
    }

    /// The render pass it was prepared for.
    pub(super) fn pass(&self) -> PassKey {
        self.pass
    }

    /// Its clear colour (linear).
    pub(super) fn clear(&self) -> [f32; 4] {
        self.clear
    }

    /// Slot `slot`'s uniform buffer.
    pub(super) fn uniforms(&self, slot: usize) -> &Buffer {
        &self.uniforms[slot]
    }
}

/// The bits of [`PipelineKind::layout`] that set 0 binds (bit 5 is the frame's set 1).
const OBJECT_SET: usize = 31;

impl PreparedShadows {
    /// Per frame slot: the atlas, its framebuffer in the shadow pass, the views' uniform
    /// block, and the set binding the atlas (through the comparison sampler) and the block.
    fn create(
        device: &Arc<Device>,
        cache: &mut PipelineCache,
        pool: &DescriptorPool,
        plan: &super::plan::ShadowPlan,
    ) -> Result<PreparedShadows> {
        let (w, h) = plan.atlas();
        let extent = vk::Extent2D { width: w, height: h };

        let mut s = PreparedShadows {
            plan: plan.clone(),
            framebuffers: Vec::new(),
            atlases: Vec::new(),
            uniforms: Vec::new(),
            sets: Vec::new(),
            views: std::array::from_fn(|_| Vec::new()),
            redraw: std::array::from_fn(|_| AtomicBool::new(true)),
        };
        for slot in 0..FRAMES_IN_FLIGHT {
            s.atlases.push(Image::new(
                device,
                &ImageDesc {
                    name: &format!("shadow atlas {slot}"),
                    extent,
                    format: gpu::DEPTH_FORMAT,
                    usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED,
                    aspect: vk::ImageAspectFlags::DEPTH,
                    samples: vk::SampleCountFlags::TYPE_1,
                    host_readable: false,
                    mip_levels: 1,
                },
            )?);
            s.uniforms.push(Buffer::new(
                device,
                &BufferDesc {
                    name: "shadow views",
                    size: super::shadow::BLOCK,
                    usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                    memory: MemoryUse::Upload,
                },
            )?);
        }
        let objects = cache.ensure_shadow()?;
        for (atlas, uniforms) in s.atlases.iter().zip(&s.uniforms) {
            s.framebuffers
                .push(Framebuffer::shadow_atlas(device, &objects.pass, atlas, extent)?);
            let set = pool.allocate(device, &objects.set)?;
            gpu::write_texture_descriptor(device, set, 0, atlas, &objects.sampler);
            gpu::write_uniform_descriptor(device, set, 1, uniforms, (0, super::shadow::BLOCK), false);
            s.sets.push(set);
        }
        Ok(s)
    }
}

/// A pool with, per frame-in-flight slot, the plan's sets: a plain set per object (its
/// mesh or its silhouettes use it), a textured set per textured object, and the shadow set.
fn descriptor_pool(device: &Arc<Device>, plan: &Plan) -> Result<DescriptorPool> {
    let set_count = plan.descriptor_sets() as u32;
    let shadowed = FRAMES_IN_FLIGHT * plan.shadows.is_some() as usize;
    let textured = (FRAMES_IN_FLIGHT * plan.object_textures.iter().flatten().flatten().count() + shadowed) as u32;
    let posed = plan.joint_slots.iter().chain(&plan.morph_slots).flatten().count();
    let skinned = (FRAMES_IN_FLIGHT * posed + shadowed) as u32;
    let mut sizes = vec![vk::DescriptorPoolSize {
        ty: vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
        descriptor_count: set_count,
    }];
    if skinned > 0 {
        sizes.push(vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER,
            descriptor_count: skinned,
        });
    }
    if textured > 0 {
        sizes.push(vk::DescriptorPoolSize {
            ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            descriptor_count: textured,
        });
    }
    DescriptorPool::new(device, set_count, &sizes, "draw descriptor pool")
}

/// An object's descriptor sets: the plain one, and the one of its mesh's layout with the
/// textures `bound` at bindings 1 to 5 (base colour, normal map, the material maps) and the
/// blocks of `posed` (buffer, offset): the joint matrices at binding 6, the morph weights at
/// 7 (the plain set twice where it binds none), their bindings written.
fn object_sets(
    device: &Device,
    cache: &mut PipelineCache,
    pool: &DescriptorPool,
    uniforms: &Buffer,
    bound: [Option<(&Image, &gpu::SamplerDesc)>; 5],
    posed: [Option<(&Buffer, u64)>; 2],
) -> Result<[vk::DescriptorSet; 2]> {
    let block = (0, std::mem::size_of::<DrawUniforms>() as u64);
    let plain = pool.allocate(device, cache.set_layout(0)?)?;
    gpu::write_uniform_descriptor(device, plain, 0, uniforms, block, true);
    let layout = bound[0].is_some() as usize
        | (bound[1].is_some() as usize) << 1
        | (bound[2].is_some() as usize) << 2
        | (posed[0].is_some() as usize) << 3
        | (posed[1].is_some() as usize) << 4;
    if layout == 0 {
        return Ok([plain, plain]);
    }
    let textured = pool.allocate(device, cache.set_layout(layout)?)?;
    gpu::write_uniform_descriptor(device, textured, 0, uniforms, block, true);
    for ((binding, range), block) in [(6, JOINT_BLOCK), (7, 16)].into_iter().zip(posed) {
        if let Some((buffer, offset)) = block {
            gpu::write_uniform_descriptor(device, textured, binding, buffer, (offset, range), false);
        }
    }
    for (binding, texture) in (1..).zip(bound) {
        if let Some((image, desc)) = texture {
            let sampler = cache.sampler(desc)?;
            gpu::write_texture_descriptor(device, textured, binding, image, sampler);
        }
    }
    Ok([plain, textured])
}
