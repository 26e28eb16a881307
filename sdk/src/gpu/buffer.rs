//! Storage buffers with their memory, and host transfers through staging.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::{Context, Device};
use super::recorder::Batch;
use crate::error::{Error, Result, VkContext};

/// A storage buffer and its memory; freed on drop.
pub struct Buffer {
    device: Arc<Device>,
    pub(crate) raw: vk::Buffer,
    allocation: Option<Allocation>,
    size: u64,
}

impl Buffer {
    /// A buffer in `location`, usable as storage and as a copy source and target.
    pub(crate) fn new(
        ctx: &Context,
        name: &str,
        size: u64,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let device = ctx.device.clone();
        if size == 0 {
            return Err(Error::InvalidArgument(format!("buffer {name}: size 0")));
        }
        let limit = device.info.max_memory_allocation_size;
        if limit > 0 && size > limit {
            return Err(Error::DeviceLimit(format!(
                "buffer {name} needs {size} bytes, more than the device's maxMemoryAllocationSize {limit}"
            )));
        }
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(
                vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_SRC
                    | vk::BufferUsageFlags::TRANSFER_DST,
            )
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid device and create info.
        let raw = unsafe { device.raw.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        device.name_object(raw, name);
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = device
            .allocator
            .lock()
            .map_err(|_| Error::Internal("allocator lock poisoned".into()))
            .and_then(|mut a| {
                a.allocate(&AllocationCreateDesc {
                    name,
                    requirements,
                    location,
                    linear: true,
                    allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                })
                .map_err(|source| Error::OutOfMemory {
                    what: format!("buffer {name}"),
                    bytes: size,
                    source,
                })
            });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.raw.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        let buffer = Buffer {
            device,
            raw,
            allocation: Some(allocation),
            size,
        };
        let a = buffer
            .allocation
            .as_ref()
            .ok_or_else(|| Error::Internal("allocation missing".into()))?;
        // SAFETY: memory and offset come from an allocation for these requirements.
        unsafe {
            buffer
                .device
                .raw
                .bind_buffer_memory(raw, a.memory(), a.offset())
        }
        .vk("vkBindBufferMemory")?;
        Ok(buffer)
    }

    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    fn mapped(&mut self) -> Option<&mut [u8]> {
        self.allocation.as_mut().and_then(|a| a.mapped_slice_mut())
    }

    /// The mapped memory, unless the context transfers through staging.
    fn direct(&mut self) -> Option<&mut [u8]> {
        if self.device.force_staging {
            return None;
        }
        self.mapped()
    }

    /// Creates a device buffer holding `data`.
    pub fn upload<T: Plain>(ctx: &Context, name: &str, data: &[T]) -> Result<Buffer> {
        Buffer::upload_with(ctx, name, data.len(), |dst: &mut [T]| {
            dst.copy_from_slice(data)
        })
    }

    /// Creates a device buffer of `count` elements that `fill` writes. Memory
    /// the host can map (unified memory, lavapipe) is filled in place, with no
    /// intermediate copy; otherwise through a staging buffer.
    pub fn upload_with<T: Plain>(
        ctx: &Context,
        name: &str,
        count: usize,
        fill: impl FnOnce(&mut [T]),
    ) -> Result<Buffer> {
        let bytes = (count * std::mem::size_of::<T>()) as u64;
        let mut buffer = Buffer::new(ctx, name, bytes, MemoryLocation::GpuOnly)?;
        if let Some(dst) = buffer.direct() {
            fill(typed_mut(dst, count)?);
            return Ok(buffer);
        }
        let mut staging = Buffer::new(ctx, "staging upload", bytes, MemoryLocation::CpuToGpu)?;
        let dst = staging
            .mapped()
            .ok_or_else(|| Error::Internal("staging buffer is not host-visible".into()))?;
        fill(typed_mut(dst, count)?);
        let mut batch = Batch::new(ctx, 0)?;
        batch.copy(&staging, &buffer, bytes);
        batch.submit_and_wait()?;
        Ok(buffer)
    }

    /// Reads `count` elements back to the host.
    pub fn download<T: Plain>(&mut self, ctx: &Context, count: usize) -> Result<Vec<T>> {
        self.read_with(ctx, count, |src: &[T]| src.to_vec())
    }

    /// Lets `read` see the first `count` elements: in place when the memory is
    /// mapped, else after a copy into a staging buffer.
    pub fn read_with<T: Plain, R>(
        &mut self,
        ctx: &Context,
        count: usize,
        read: impl FnOnce(&[T]) -> R,
    ) -> Result<R> {
        let bytes = (count * std::mem::size_of::<T>()) as u64;
        if bytes > self.size {
            return Err(Error::InvalidArgument(format!(
                "read of {bytes} bytes from a buffer of {}",
                self.size
            )));
        }
        if let Some(src) = self.direct() {
            return Ok(read(typed_mut(src, count)?));
        }
        let mut staging = Buffer::new(ctx, "staging download", bytes, MemoryLocation::GpuToCpu)?;
        let mut batch = Batch::new(ctx, 0)?;
        batch.copy(self, &staging, bytes);
        batch.submit_and_wait()?;
        let src = staging
            .mapped()
            .ok_or_else(|| Error::Internal("staging buffer is not host-visible".into()))?;
        Ok(read(typed_mut(src, count)?))
    }
}

/// The first `count` elements of mapped memory as `T`s.
fn typed_mut<T: Plain>(bytes: &mut [u8], count: usize) -> Result<&mut [T]> {
    let size = std::mem::size_of::<T>();
    if bytes.len() < count * size || bytes.as_ptr().align_offset(std::mem::align_of::<T>()) != 0 {
        return Err(Error::Internal(
            "mapped memory is too small or misaligned".into(),
        ));
    }
    // SAFETY: length and alignment checked; `Plain` types accept any bits.
    Ok(unsafe { std::slice::from_raw_parts_mut(bytes.as_mut_ptr().cast(), count) })
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if let Some(allocation) = self.allocation.take() {
            if let Ok(mut a) = self.device.allocator.lock() {
                let _ = a.free(allocation);
            }
        }
        // SAFETY: batches wait for completion, so the GPU no longer uses it.
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
    }
}

/// A byte range of a buffer bound to one descriptor.
#[derive(Clone, Copy)]
pub struct BufferRange<'a> {
    pub buffer: &'a Buffer,
    pub offset: u64,
    pub size: u64,
}

impl<'a> BufferRange<'a> {
    /// The whole buffer.
    pub fn whole(buffer: &'a Buffer) -> Self {
        BufferRange {
            buffer,
            offset: 0,
            size: buffer.size,
        }
    }
}

/// Plain GPU data: no padding, every bit pattern valid.
///
/// # Safety
/// Implement only for such types.
pub unsafe trait Plain: Copy + Default + 'static {}
// SAFETY: scalars and arrays of scalars.
unsafe impl Plain for f32 {}
unsafe impl Plain for u32 {}
unsafe impl Plain for [f32; 4] {}
