//! Records compute work into one command buffer, submits it and waits, and
//! reads back GPU timestamps.

use ash::vk;

use super::buffer::{Buffer, BufferRange};
use super::context::Context;
use super::kernel::Kernel;
use crate::error::{Error, Result, VkContext};

const SETS_PER_POOL: u32 = 256;
const BUFFERS_PER_SET: u32 = 12;

/// GPU time of one labelled span between two timestamps.
#[derive(Clone, Debug, serde::Serialize)]
pub struct GpuSpan {
    pub label: String,
    pub milliseconds: f64,
}

/// One submission: dispatches, copies, barriers and timestamps.
///
/// Every buffer a batch binds or copies is borrowed for the batch's whole
/// life `'a`, so none can be dropped before [`Batch::submit_and_wait`] has
/// waited for the GPU (or before an unsubmitted batch is dropped). This
/// compiles:
///
/// ```no_run
/// # fn f(ctx: &matmip::gpu::Context, kernel: &matmip::gpu::Kernel) -> matmip::Result<()> {
/// use matmip::gpu::{Batch, Buffer, BufferRange};
/// let buffer = Buffer::upload(ctx, "scratch", &[0u32; 16])?;
/// let mut batch = Batch::new(ctx, 0)?;
/// batch.dispatch(kernel, &[BufferRange::whole(&buffer)], &[], [1, 1, 1])?;
/// batch.submit_and_wait()?;
/// # Ok(()) }
/// ```
///
/// and this, which drops the buffer while the batch still refers to it, does not:
///
/// ```compile_fail,E0597
/// # fn f(ctx: &matmip::gpu::Context, kernel: &matmip::gpu::Kernel) -> matmip::Result<()> {
/// use matmip::gpu::{Batch, Buffer, BufferRange};
/// let mut batch = Batch::new(ctx, 0)?;
/// {
///     let buffer = Buffer::upload(ctx, "scratch", &[0u32; 16])?;
///     batch.dispatch(kernel, &[BufferRange::whole(&buffer)], &[], [1, 1, 1])?;
/// }
/// batch.submit_and_wait()?;
/// # Ok(()) }
/// ```
///
/// Each batch records into its own transient command pool, so threads that
/// share a [`Context`] never use one pool at the same time (Vulkan requires
/// a pool and its command buffers to be externally synchronised).
pub struct Batch<'a> {
    ctx: &'a Context,
    command_pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    pools: Vec<vk::DescriptorPool>,
    queries: Option<vk::QueryPool>,
    query_capacity: u32,
    marks: Vec<String>,
}

impl<'a> Batch<'a> {
    /// Starts recording; `timestamps` is the most marks [`Batch::mark`] may add
    /// (0: none; also none when the device lacks timestamps).
    pub fn new(ctx: &'a Context, timestamps: u32) -> Result<Batch<'a>> {
        let raw = &ctx.device.raw;
        let family = ctx
            .device
            .info
            .compute_queue_family
            .ok_or_else(|| Error::NoDevice("no compute queue".into()))?;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: the family is the context's compute family; Drop destroys the pool.
        let command_pool =
            unsafe { raw.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")?;
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool is this batch's own; destroying it frees the buffer.
        let cmd = match unsafe { raw.allocate_command_buffers(&info) } {
            Ok(buffers) => buffers[0],
            Err(result) => {
                unsafe { raw.destroy_command_pool(command_pool, None) };
                return Err(Error::Vulkan {
                    call: "vkAllocateCommandBuffers",
                    result,
                });
            }
        };
        let mut batch = Batch {
            ctx,
            command_pool,
            cmd,
            pools: vec![],
            queries: None,
            query_capacity: 0,
            marks: vec![],
        };
        unsafe {
            raw.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
        }
        if timestamps > 0 && ctx.device.info.timestamps {
            let qi = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(timestamps);
            let q = unsafe { raw.create_query_pool(&qi, None) }.vk("vkCreateQueryPool")?;
            batch.queries = Some(q);
            batch.query_capacity = timestamps;
            unsafe { raw.cmd_reset_query_pool(cmd, q, 0, timestamps) };
        }
        Ok(batch)
    }

    /// Writes a timestamp after all work recorded so far; spans are measured between marks.
    pub fn mark(&mut self, label: impl Into<String>) {
        let Some(q) = self.queries else { return };
        if self.marks.len() as u32 >= self.query_capacity {
            return;
        }
        // SAFETY: recording; the query index is in range.
        unsafe {
            self.ctx.device.raw.cmd_write_timestamp(
                self.cmd,
                vk::PipelineStageFlags::ALL_COMMANDS,
                q,
                self.marks.len() as u32,
            )
        };
        self.marks.push(label.into());
    }

    fn descriptor_set(&mut self, kernel: &Kernel) -> Result<vk::DescriptorSet> {
        let raw = &self.ctx.device.raw;
        let layouts = [kernel.set_layout];
        if let Some(&pool) = self.pools.last() {
            let info = vk::DescriptorSetAllocateInfo::default()
                .descriptor_pool(pool)
                .set_layouts(&layouts);
            // SAFETY: the pool and layout belong to this device.
            match unsafe { raw.allocate_descriptor_sets(&info) } {
                Ok(sets) => return Ok(sets[0]),
                Err(vk::Result::ERROR_OUT_OF_POOL_MEMORY)
                | Err(vk::Result::ERROR_FRAGMENTED_POOL) => {}
                Err(result) => {
                    return Err(Error::Vulkan {
                        call: "vkAllocateDescriptorSets",
                        result,
                    })
                }
            }
        }
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(SETS_PER_POOL * BUFFERS_PER_SET)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(SETS_PER_POOL)
            .pool_sizes(&sizes);
        let pool =
            unsafe { raw.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        self.pools.push(pool);
        let info = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool)
            .set_layouts(&layouts);
        Ok(unsafe { raw.allocate_descriptor_sets(&info) }.vk("vkAllocateDescriptorSets")?[0])
    }

    /// Records one dispatch of `kernel` with `bindings` (in binding order) and
    /// push constants, over `groups` workgroups.
    pub fn dispatch(
        &mut self,
        kernel: &Kernel,
        bindings: &[BufferRange<'a>],
        push: &[u8],
        groups: [u32; 3],
    ) -> Result<()> {
        let spec = kernel.spec;
        if bindings.len() as u32 != spec.storage_buffers || bindings.len() as u32 > BUFFERS_PER_SET
        {
            return Err(Error::InvalidArgument(format!(
                "kernel {} takes {} buffers, got {}",
                spec.name,
                spec.storage_buffers,
                bindings.len()
            )));
        }
        if push.len() as u32 != spec.push_constant_bytes {
            return Err(Error::InvalidArgument(format!(
                "kernel {} takes {} bytes of push constants, got {}",
                spec.name,
                spec.push_constant_bytes,
                push.len()
            )));
        }
        let limits = self.ctx.device.info.max_compute_workgroup_count;
        if groups.iter().zip(limits).any(|(&g, l)| g == 0 || g > l) {
            return Err(Error::InvalidArgument(format!(
                "kernel {}: workgroup count {groups:?} outside 1..={limits:?}",
                spec.name
            )));
        }
        let set = self.descriptor_set(kernel)?;
        let infos: Vec<_> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorBufferInfo::default()
                    .buffer(b.buffer.raw)
                    .offset(b.offset)
                    .range(b.size)
            })
            .collect();
        let writes: Vec<_> = infos
            .iter()
            .enumerate()
            .map(|(i, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(i as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(std::slice::from_ref(info))
            })
            .collect();
        let raw = &self.ctx.device.raw;
        // SAFETY: recording state; every handle belongs to this device, and
        // the buffers are borrowed for the batch's life.
        unsafe {
            raw.update_descriptor_sets(&writes, &[]);
            raw.cmd_bind_pipeline(self.cmd, vk::PipelineBindPoint::COMPUTE, kernel.pipeline);
            raw.cmd_bind_descriptor_sets(
                self.cmd,
                vk::PipelineBindPoint::COMPUTE,
                kernel.layout,
                0,
                &[set],
                &[],
            );
            if !push.is_empty() {
                raw.cmd_push_constants(
                    self.cmd,
                    kernel.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    push,
                );
            }
            raw.cmd_dispatch(self.cmd, groups[0], groups[1], groups[2]);
        }
        Ok(())
    }

    /// Makes all earlier shader writes and copies visible to later shaders and copies.
    pub fn barrier(&mut self) {
        let barrier = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(
                vk::AccessFlags::SHADER_READ
                    | vk::AccessFlags::SHADER_WRITE
                    | vk::AccessFlags::TRANSFER_READ,
            );
        let stages = vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER;
        // SAFETY: recording state.
        unsafe {
            self.ctx.device.raw.cmd_pipeline_barrier(
                self.cmd,
                stages,
                stages,
                vk::DependencyFlags::empty(),
                &[barrier],
                &[],
                &[],
            )
        };
    }

    /// Copies the first `bytes` of `src` into `dst`.
    pub fn copy(&mut self, src: &'a Buffer, dst: &'a Buffer, bytes: u64) {
        let region = vk::BufferCopy::default().size(bytes);
        // SAFETY: recording state; sizes were checked by the callers.
        unsafe {
            self.ctx
                .device
                .raw
                .cmd_copy_buffer(self.cmd, src.raw, dst.raw, &[region])
        };
    }

    /// Copies `bytes` of `src` from `src_offset` into `dst` at `dst_offset`.
    pub fn copy_region(
        &mut self,
        src: &'a Buffer,
        src_offset: u64,
        dst: &'a Buffer,
        dst_offset: u64,
        bytes: u64,
    ) {
        let region = vk::BufferCopy::default()
            .src_offset(src_offset)
            .dst_offset(dst_offset)
            .size(bytes);
        // SAFETY: recording state; ranges were checked by the callers.
        unsafe {
            self.ctx
                .device
                .raw
                .cmd_copy_buffer(self.cmd, src.raw, dst.raw, &[region])
        };
    }

    /// Submits, waits for completion and returns the spans between consecutive marks.
    pub fn submit_and_wait(self) -> Result<Vec<GpuSpan>> {
        let device = &self.ctx.device;
        let raw = &device.raw;
        // SAFETY: recording ends here; the fence is waited on before returning.
        unsafe {
            raw.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            let fence = raw
                .create_fence(&vk::FenceCreateInfo::default(), None)
                .vk("vkCreateFence")?;
            let cmds = [self.cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            let submitted = match device.queue.lock() {
                Ok(queue) => raw
                    .queue_submit(*queue, &[submit], fence)
                    .vk("vkQueueSubmit"),
                Err(_) => Err(Error::Internal("queue lock poisoned".into())),
            };
            let waited = submitted.and_then(|_| {
                raw.wait_for_fences(&[fence], true, u64::MAX)
                    .vk("vkWaitForFences")
            });
            raw.destroy_fence(fence, None);
            waited?;
        }
        self.spans()
    }

    fn spans(&self) -> Result<Vec<GpuSpan>> {
        let Some(q) = self.queries else {
            return Ok(vec![]);
        };
        let n = self.marks.len();
        if n < 2 {
            return Ok(vec![]);
        }
        let mut ticks = vec![0u64; n];
        // SAFETY: the queries were written by the completed submission.
        unsafe {
            self.ctx.device.raw.get_query_pool_results(
                q,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        let period = self.ctx.device.info.timestamp_period_ns as f64;
        Ok((1..n)
            .map(|i| GpuSpan {
                label: self.marks[i].clone(),
                milliseconds: ticks[i].wrapping_sub(ticks[i - 1]) as f64 * period * 1e-6,
            })
            .collect())
    }
}

impl Drop for Batch<'_> {
    fn drop(&mut self) {
        let raw = &self.ctx.device.raw;
        // SAFETY: submit_and_wait waited for completion; an unsubmitted buffer is idle.
        unsafe {
            for &pool in &self.pools {
                raw.destroy_descriptor_pool(pool, None);
            }
            if let Some(q) = self.queries {
                raw.destroy_query_pool(q, None);
            }
            raw.destroy_command_pool(self.command_pool, None);
        }
    }
}

/// Serialises push constants: a list of 32-bit values.
pub fn push_words(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_ne_bytes()).collect()
}
