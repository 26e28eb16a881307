//! Compute kernels: a SPIR-V module with its binding and push-constant
//! declaration, built into a pipeline through the context's pipeline cache.

use std::sync::Arc;

use ash::vk;

use super::context::Device;
use crate::error::{Error, Result, VkContext};

/// What the Rust side declares about a shader. A test reflects the SPIR-V
/// with naga and checks it against this.
#[derive(Debug)]
pub struct KernelSpec {
    /// The shader's file stem in `shaders/`.
    pub name: &'static str,
    pub spirv: &'static [u32],
    /// Storage buffers at set 0, bindings 0..storage_buffers.
    pub storage_buffers: u32,
    /// Bytes of push constants.
    pub push_constant_bytes: u32,
    /// `local_size` of the shader.
    pub workgroup: [u32; 3],
}

impl KernelSpec {
    /// The declaration of a kernel with 64 x 1 x 1 workgroups, matmip's shape
    /// (measured fastest on lavapipe).
    pub const fn linear(
        name: &'static str,
        spirv: &'static [u32],
        storage_buffers: u32,
        push_constant_bytes: u32,
    ) -> KernelSpec {
        KernelSpec {
            name,
            spirv,
            storage_buffers,
            push_constant_bytes,
            workgroup: [64, 1, 1],
        }
    }
}

/// A compute pipeline and its layouts; destroyed on drop.
pub struct Kernel {
    device: Arc<Device>,
    pub(crate) spec: &'static KernelSpec,
    pub(crate) set_layout: vk::DescriptorSetLayout,
    pub(crate) layout: vk::PipelineLayout,
    pub(crate) pipeline: vk::Pipeline,
}

impl Kernel {
    /// The pipeline of `spec` with specialization constants `constants`
    /// (constant_id i = constants[i], 32-bit each).
    pub(crate) fn new(
        device: Arc<Device>,
        spec: &'static KernelSpec,
        constants: &[u32],
    ) -> Result<Kernel> {
        let max_push = device.info.max_push_constants_size;
        if spec.push_constant_bytes > max_push {
            return Err(Error::NoDevice(format!(
                "kernel {} needs {} bytes of push constants, the device allows {max_push}",
                spec.name, spec.push_constant_bytes
            )));
        }
        let raw = &device.raw;
        let bindings: Vec<_> = (0..spec.storage_buffers)
            .map(|i| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        // Build into a half-made kernel so Drop cleans up whatever was created.
        let mut kernel = Kernel {
            device: device.clone(),
            spec,
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
        };
        // SAFETY: valid device; create infos outlive the calls.
        unsafe {
            kernel.set_layout = raw
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                    None,
                )
                .vk("vkCreateDescriptorSetLayout")?;
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .size(spec.push_constant_bytes)];
            let set_layouts = [kernel.set_layout];
            let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
            if spec.push_constant_bytes > 0 {
                layout_info = layout_info.push_constant_ranges(&ranges);
            }
            kernel.layout = raw
                .create_pipeline_layout(&layout_info, None)
                .vk("vkCreatePipelineLayout")?;
            let module = raw
                .create_shader_module(
                    &vk::ShaderModuleCreateInfo::default().code(spec.spirv),
                    None,
                )
                .vk("vkCreateShaderModule")?;
            let entries: Vec<_> = (0..constants.len() as u32)
                .map(|i| vk::SpecializationMapEntry {
                    constant_id: i,
                    offset: 4 * i,
                    size: 4,
                })
                .collect();
            let data: Vec<u8> = constants.iter().flat_map(|c| c.to_ne_bytes()).collect();
            let specialization = vk::SpecializationInfo::default()
                .map_entries(&entries)
                .data(&data);
            let mut stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            if !constants.is_empty() {
                stage = stage.specialization_info(&specialization);
            }
            let info = vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(kernel.layout);
            let created = raw.create_compute_pipelines(device.pipeline_cache, &[info], None);
            raw.destroy_shader_module(module, None);
            kernel.pipeline = created.map_err(|(_, result)| Error::Vulkan {
                call: "vkCreateComputePipelines",
                result,
            })?[0];
            device.name_object(kernel.pipeline, spec.name);
        }
        Ok(kernel)
    }
}

impl Drop for Kernel {
    fn drop(&mut self) {
        // SAFETY: batches finish before kernels can be dropped; null handles are ignored.
        unsafe {
            self.device.raw.destroy_pipeline(self.pipeline, None);
            self.device.raw.destroy_pipeline_layout(self.layout, None);
            self.device
                .raw
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
