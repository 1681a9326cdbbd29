//! The pipeline cache: every long-lived object a pipeline is made of — shader modules, the two
//! descriptor set and pipeline layouts, render passes, pipelines and samplers — created the
//! first time a plan needs it and kept for the renderer's life. Its invariant: an object is
//! created once per key, and none is destroyed while the renderer lives (a pending frame may
//! use any of them; the renderer waits for its frames before dropping the cache).

use std::collections::HashMap;
use std::sync::Arc;

use ash::vk;

use super::program::{spirv, MeshPipeline, PassKey, PipelineKind};
use crate::vk::{
    self as gpu, DescriptorSetLayout, Device, GraphicsPipelineDesc, Pipeline, PipelineLayout, RenderPass, Sampler,
    SamplerDesc, ShaderModule,
};
use crate::{Error, Result};

/// See the module docs.
pub(super) struct PipelineCache {
    // Field order is drop order: pipelines before the passes, layouts and modules they use.
    pipelines: HashMap<(PipelineKind, PassKey), Pipeline>,
    /// One sampler per kind of texture sampling met so far.
    samplers: HashMap<SamplerDesc, Sampler>,
    passes: HashMap<PassKey, RenderPass>,
    modules: HashMap<&'static str, ShaderModule>,
    /// By [`PipelineKind::layout`]: the uniform block, with the texture (binding 1), the
    /// normal map (binding 2), the material maps (3 to 5), the joint matrices (6) and the
    /// morph weights (7) by bits. A layout per combination
    /// rather than one with unwritten bindings, which crash lavapipe (Mesa 22.3).
    /// Created at first use, so a scene builds only the layouts it draws with.
    layouts: HashMap<usize, (PipelineLayout, DescriptorSetLayout)>,
    /// The shadow pass's objects, created with the first shadowed scene: the frame's shadow
    /// set (set 1: the atlas and the light views), the depth-only pass, the layout of its
    /// pipelines (push constants alone) and the atlas's comparison sampler.
    shadow: Option<ShadowObjects>,
    /// Pipelines created so far.
    created: usize,
    device: Arc<Device>,
}

/// See [`PipelineCache::shadow`].
pub(super) struct ShadowObjects {
    pub(super) set: DescriptorSetLayout,
    pub(super) pass: RenderPass,
    pub(super) layout: PipelineLayout,
    pub(super) sampler: Sampler,
}

/// The key the shadow pass's pipelines are kept under: its pass is the same for every frame.
const SHADOW_PASS: PassKey = PassKey {
    format: gpu::DEPTH_FORMAT,
    samples: vk::SampleCountFlags::TYPE_1,
    host_read: false,
    outputs: super::program::Outputs {
        normal: false,
        id: false,
        depth: false,
    },
};

impl PipelineCache {
    /// The cache of `device`, empty.
    pub(super) fn new(device: &Arc<Device>) -> Result<PipelineCache> {
        Ok(PipelineCache {
            pipelines: HashMap::new(),
            samplers: HashMap::new(),
            passes: HashMap::new(),
            modules: HashMap::new(),
            layouts: HashMap::new(),
            shadow: None,
            created: 0,
            device: device.clone(),
        })
    }

    /// Creates layout `i` (see [`PipelineKind::layout`]) the first time: the uniform block
    /// at binding 0, the base colour texture at 1 where bit 0 is set, the normal map at 2
    /// where bit 1 is, the material maps at 3 to 5 where bit 2 is, the joint matrices at 6
    /// where bit 3 is, the morph weights at 7 where bit 4 is.
    fn ensure_layout(&mut self, i: usize) -> Result<&(PipelineLayout, DescriptorSetLayout)> {
        if !self.layouts.contains_key(&i) {
            let binding = |b: u32, ty: vk::DescriptorType, stages: vk::ShaderStageFlags| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(ty)
                    .descriptor_count(1)
                    .stage_flags(stages)
            };
            let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
            let mut bindings = vec![binding(0, vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC, stages)];
            for (bit, at) in [(1, &[1][..]), (2, &[2][..]), (4, &[3, 4, 5][..])] {
                if i & bit != 0 {
                    bindings.extend(at.iter().map(|&b| {
                        binding(
                            b,
                            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                            vk::ShaderStageFlags::FRAGMENT,
                        )
                    }));
                }
            }
            for (bit, at) in [(8, 6), (16, 7)] {
                if i & bit != 0 {
                    bindings.push(binding(
                        at,
                        vk::DescriptorType::UNIFORM_BUFFER,
                        vk::ShaderStageFlags::VERTEX,
                    ));
                }
            }
            let set = DescriptorSetLayout::new(&self.device, &bindings, &format!("set layout {i}"))?;
            let name = format!("pipeline layout {i}");
            if i & 32 != 0 {
                self.ensure_shadow()?;
            }
            let pipeline = match &self.shadow {
                Some(shadow) if i & 32 != 0 => PipelineLayout::new(&self.device, &[&set, &shadow.set], &name)?,
                _ => PipelineLayout::new(&self.device, &[&set], &name)?,
            };
            self.layouts.insert(i, (pipeline, set));
        }
        self.layouts
            .get(&i)
            .ok_or(Error::Internal("a layout just created".into()))
    }

    /// The pipeline `kind` in `pass`'s render pass (the shadow pass's, for its pipelines),
    /// if created.
    pub(super) fn pipeline(&self, kind: PipelineKind, pass: PassKey) -> Option<&Pipeline> {
        match kind {
            PipelineKind::Shadow { .. } => self.pipelines.get(&(kind, SHADOW_PASS)),
            _ => self.pipelines.get(&(kind, pass)),
        }
    }

    /// The shadow pass's objects, created the first time.
    pub(super) fn ensure_shadow(&mut self) -> Result<&ShadowObjects> {
        if self.shadow.is_none() {
            let binding = |b: u32, ty: vk::DescriptorType| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(ty)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::FRAGMENT)
            };
            let bindings = [
                binding(0, vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
                binding(1, vk::DescriptorType::UNIFORM_BUFFER),
            ];
            self.shadow = Some(ShadowObjects {
                set: DescriptorSetLayout::new(&self.device, &bindings, "shadow set layout")?,
                pass: gpu::create_shadow_pass(&self.device)?,
                layout: PipelineLayout::shadow(&self.device)?,
                sampler: Sampler::depth_compare(&self.device)?,
            });
        }
        self.shadow
            .as_ref()
            .ok_or(Error::Internal("the shadow objects just created".into()))
    }

    /// The shadow pass's objects, if a shadowed scene created them.
    pub(super) fn shadow(&self) -> Result<&ShadowObjects> {
        self.shadow
            .as_ref()
            .ok_or(Error::Internal("a shadowed scene prepared elsewhere".into()))
    }

    /// The render pass `key` describes, if created.
    pub(super) fn pass(&self, key: PassKey) -> Option<&RenderPass> {
        self.passes.get(&key)
    }

    /// Pipeline layout `i` (see [`PipelineKind::layout`]), created with a pipeline that uses it.
    pub(super) fn pipeline_layout(&self, i: usize) -> Result<&PipelineLayout> {
        (self.layouts.get(&i).map(|l| &l.0)).ok_or(Error::Internal("a layout no pipeline was created with".into()))
    }

    /// The descriptor set layout of pipeline layout `i`, created the first time.
    pub(super) fn set_layout(&mut self, i: usize) -> Result<&DescriptorSetLayout> {
        Ok(&self.ensure_layout(i)?.1)
    }

    /// The sampler `desc` describes, created the first time.
    pub(super) fn sampler(&mut self, desc: &SamplerDesc) -> Result<&Sampler> {
        if !self.samplers.contains_key(desc) {
            let sampler = Sampler::new(&self.device, desc)?;
            self.samplers.insert(*desc, sampler);
        }
        self.samplers
            .get(desc)
            .ok_or(Error::Internal("a sampler just created".into()))
    }

    /// How many pipelines it has created.
    pub(super) fn created(&self) -> usize {
        self.created
    }
}

impl PipelineCache {
    fn module(&mut self, name: &'static str) -> Result<vk::ShaderModule> {
        if let Some(m) = self.modules.get(name) {
            return Ok(m.raw);
        }
        let spv = spirv(name).ok_or(Error::Shader {
            name,
            message: "not embedded".into(),
        })?;
        let m = ShaderModule::new(&self.device, name, spv)?;
        let raw = m.raw;
        self.modules.insert(name, m);
        Ok(raw)
    }

    /// Creates the render pass `pass_key` describes, once per renderer.
    pub(super) fn ensure_pass(&mut self, pass_key: PassKey) -> Result<()> {
        if !self.passes.contains_key(&pass_key) {
            let pass = gpu::create_render_pass(
                &self.device,
                pass_key.format,
                pass_key.samples,
                pass_key.host_read,
                &pass_key.outputs.formats(),
            )?;
            self.passes.insert(pass_key, pass);
        }
        Ok(())
    }

    /// Creates the pipeline `kind` in `pass_key`'s render pass, once per renderer.
    pub(super) fn ensure_pipeline(&mut self, kind: PipelineKind, pass_key: PassKey) -> Result<()> {
        if self.pipeline(kind, pass_key).is_some() {
            return Ok(());
        }
        if let PipelineKind::Shadow { stride } = kind {
            self.ensure_shadow()?;
            self.module("shadow.vert.spv")?;
            let (Some(vm), Some(shadow)) = (self.modules.get("shadow.vert.spv"), self.shadow.as_ref()) else {
                return Err(Error::Internal(
                    "the shadow pass's module or objects, just created".into(),
                ));
            };
            let broken = super::program::fault("shadow-bias");
            let bias = (
                crate::scene::Shadows::CONSTANT_BIAS * broken,
                crate::scene::Shadows::SLOPE_BIAS * broken,
            );
            let pipeline = gpu::create_shadow_pipeline(&self.device, vm, stride, bias, &shadow.layout, &shadow.pass)?;
            self.pipelines.insert((kind, SHADOW_PASS), pipeline);
            self.created += 1;
            return Ok(());
        }
        self.ensure_pass(pass_key)?;
        let leaves_passes = matches!(
            kind,
            PipelineKind::Edges | PipelineKind::Mesh(MeshPipeline { blend: true, .. })
        );
        if leaves_passes && pass_key.outputs.any() && !self.device.independent_blend {
            return Err(Error::Unsupported(
                "silhouettes or blended surfaces beside the output passes (the device lacks the independentBlend feature)"
                    .into(),
            ));
        }
        let blended = matches!(kind, PipelineKind::Mesh(MeshPipeline { blend: true, .. }));
        if blended && pass_key.format == super::program::FLOAT_FORMAT && !self.device.float_blend {
            return Err(Error::Unsupported(
                "blended surfaces in a float colour attachment (the device cannot blend R32G32B32A32_SFLOAT)".into(),
            ));
        }
        let (vert, frag, layout, spec, cull) = kind.program(pass_key)?;
        self.ensure_layout(kind.layout())?;
        self.module(vert)?;
        self.module(frag)?;
        let (Some(vm), Some(fm), Some(pass), Some((pipeline_layout, _))) = (
            self.modules.get(vert),
            self.modules.get(frag),
            self.passes.get(&pass_key),
            self.layouts.get(&kind.layout()),
        ) else {
            return Err(Error::Shader {
                name: "mesh",
                message: "module missing".into(),
            });
        };
        let name = format!("pipeline {kind:?} {pass_key:?}");
        let pipeline = gpu::create_graphics_pipeline(
            &self.device,
            &GraphicsPipelineDesc {
                name: &name,
                vertex: vm,
                fragment: fm,
                spec_constants: &spec,
                layout: &layout,
                pipeline_layout,
                render_pass: pass,
                lines: kind == PipelineKind::Edges,
                cull: cull.flags(),
                samples: pass_key.samples,
                sample_shading: matches!(kind, PipelineKind::Mesh(m) if m.per_sample),
                extra_attachments: pass_key.outputs.formats().len(),
                // A translucent surface leaves the passes to what lies behind it.
                writes_extras: matches!(kind, PipelineKind::Mesh(m) if !m.blend),
                blend: matches!(kind, PipelineKind::Mesh(m) if m.blend),
            },
        )?;
        self.pipelines.insert((kind, pass_key), pipeline);
        self.created += 1;
        Ok(())
    }
}
