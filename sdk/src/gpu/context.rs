//! The Vulkan context: headless instance, chosen device, one compute queue,
//! the memory allocator and the pipeline cache. Every other GPU object keeps
//! an `Arc<Device>` so teardown happens in the right order.

use std::collections::HashMap;
use std::ffi::{c_char, CStr};
use std::mem::ManuallyDrop;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use rayon::prelude::*;

use super::device::{self, DeviceInfo};
use super::kernel::{Kernel, KernelSpec};
use super::pipeline_cache;
use super::validation::{self, Validation, ValidationLog};
use crate::error::{Error, Result, VkContext};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to create a [`Context`].
#[derive(Clone, Debug)]
pub struct ContextOptions {
    /// Device index or name fragment; `None` reads `MATMIP_DEVICE`, then picks the best.
    pub device: Option<String>,
    pub validation: Validation,
    /// Folder where the pipeline cache is kept between runs (`None`: in memory only).
    pub pipeline_cache_dir: Option<PathBuf>,
    /// Caps the bytes bound per storage-buffer descriptor below the device's
    /// `maxStorageBufferRange`, which forces banded dispatches (used by tests).
    pub max_binding_bytes: Option<u64>,
    /// Transfer through staging buffers even where device memory is
    /// host-visible, as on discrete GPUs (lets tests cover that path anywhere).
    pub force_staging: bool,
}

impl ContextOptions {
    /// The device asked for: `device`, else `MATMIP_DEVICE`; `None` lets
    /// the ranking pick.
    pub fn device_selector(&self) -> Option<String> {
        self.device
            .clone()
            .or_else(|| std::env::var("MATMIP_DEVICE").ok())
    }
}

impl Default for ContextOptions {
    fn default() -> Self {
        ContextOptions {
            device: None,
            validation: Validation::Auto,
            pipeline_cache_dir: None,
            max_binding_bytes: None,
            force_staging: false,
        }
    }
}

/// The owner of the raw Vulkan handles, destroyed last.
pub(crate) struct Device {
    _entry: ash::Entry,
    instance: ash::Instance,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Keeps the messenger's user data alive until the messenger is destroyed.
    _log: ValidationLog,
    /// Names objects for validation messages; only with matmip's own messenger.
    object_names: Option<ash::ext::debug_utils::Device>,
    pub(crate) raw: ash::Device,
    pub(crate) queue: Mutex<vk::Queue>,
    pub(crate) allocator: ManuallyDrop<Mutex<Allocator>>,
    pub(crate) pipeline_cache: vk::PipelineCache,
    pipeline_cache_file: Option<PathBuf>,
    pub(crate) info: DeviceInfo,
    pub(crate) max_binding_bytes: u64,
    pub(crate) force_staging: bool,
    /// matmip created the VkDevice and VkInstance (else an engine owns them).
    owned: bool,
}

impl Device {
    /// Gives `handle` the name `name` in validation messages (when the
    /// validation layer is on).
    pub(crate) fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        let (Some(names), Ok(name)) = (&self.object_names, std::ffi::CString::new(name)) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: a live handle of this device; a failure only loses the name.
        let _ = unsafe { names.set_debug_utils_object_name(&info) };
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: every object created from this device holds an Arc to it,
        // so none is alive now; destruction follows creation in reverse.
        unsafe {
            let _ = self.raw.device_wait_idle();
            if let Some(path) = &self.pipeline_cache_file {
                if let Ok(data) = self.raw.get_pipeline_cache_data(self.pipeline_cache) {
                    pipeline_cache::write(path, &data);
                }
            }
            self.raw.destroy_pipeline_cache(self.pipeline_cache, None);
            ManuallyDrop::drop(&mut self.allocator);
            if self.owned {
                self.raw.destroy_device(None);
                if let Some((loader, messenger)) = self.messenger.take() {
                    loader.destroy_debug_utils_messenger(messenger, None);
                }
                self.instance.destroy_instance(None);
            }
        }
    }
}

/// A matmip GPU context. Share one by reference between threads, or create
/// one per thread: every [`Batch`](super::recorder::Batch) records into its
/// own command pool, and the queue, allocator and kernel cache are locked.
pub struct Context {
    pub(crate) device: Arc<Device>,
    kernels: Mutex<KernelCache>,
    compile_progress: Mutex<Option<CompileProgress>>,
    log: ValidationLog,
}

/// Built pipelines by kernel name and specialization constants.
type KernelCache = HashMap<(&'static str, Vec<u32>), Arc<Kernel>>;

/// Called with (built, total) while a call builds pipelines that were not cached.
pub type CompileProgress = Box<dyn Fn(usize, usize) + Send + Sync>;

/// A kernel and its specialization constants (constant_id i = `.1[i]`).
pub type KernelRequest = (&'static KernelSpec, Vec<u32>);

impl Context {
    /// Creates a headless compute context (no surface, no window system).
    pub fn new(options: &ContextOptions) -> Result<Context> {
        let log = ValidationLog::default();
        // SAFETY: loading the system Vulkan loader.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            Error::NoDevice(format!("cannot load the Vulkan loader (libvulkan1): {e}"))
        })?;
        let want_validation = options.validation.wanted();
        let have_layer = unsafe { entry.enumerate_instance_layer_properties() }
            .unwrap_or_default()
            .iter()
            .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
        if options.validation == Validation::Required && !have_layer {
            return Err(Error::NoDevice(
                "the validation layer VK_LAYER_KHRONOS_validation is required but not installed (vulkan-validationlayers)".into(),
            ));
        }
        let validation = want_validation && have_layer;
        let layers: Vec<*const c_char> = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let mut extensions: Vec<*const c_char> = vec![];
        if validation {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        let app = vk::ApplicationInfo::default()
            .application_name(c"matmip")
            .engine_name(c"matmip")
            .api_version(vk::API_VERSION_1_2);
        let mut messenger_info = validation::messenger_info(&log);
        let mut create = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if validation {
            create = create.push_next(&mut messenger_info);
        }
        // SAFETY: the create info and everything it points to outlive the call.
        let instance = unsafe { entry.create_instance(&create, None) }.map_err(|r| match r {
            vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoDevice(
                "no Vulkan driver is installed (VK_ERROR_INCOMPATIBLE_DRIVER)".into(),
            ),
            result => Error::Vulkan {
                call: "vkCreateInstance",
                result,
            },
        })?;
        let messenger = if validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            match unsafe {
                loader.create_debug_utils_messenger(&validation::messenger_info(&log), None)
            } {
                Ok(m) => Some((loader, m)),
                Err(result) => {
                    unsafe { instance.destroy_instance(None) };
                    return Err(Error::Vulkan {
                        call: "vkCreateDebugUtilsMessengerEXT",
                        result,
                    });
                }
            }
        } else {
            None
        };
        // From here on a failure must still destroy the instance: build a
        // guard that does so unless the device takes ownership.
        let mut guard = InstanceGuard {
            instance,
            messenger,
            armed: true,
        };
        let selector = options.device_selector();
        let devices = device::enumerate(&guard.instance)?;
        let (physical, info) = device::choose(&devices, selector.as_deref())?;
        let queue_family = info
            .compute_queue_family
            .ok_or_else(|| Error::NoDevice("no compute queue".into()))?;
        let raw = create_device(&guard.instance, physical, queue_family, &info)?;
        let (instance, messenger) = guard.release();
        let parts = Parts {
            entry,
            instance,
            messenger,
            raw,
            physical,
            info,
            queue_family,
            queue_index: 0,
            owned: true,
        };
        Self::assemble(parts, options, log)
    }

    /// A context on an engine's Vulkan device: matmip borrows the instance,
    /// device and queue (the engine keeps ownership and must outlive the
    /// context) and creates only its own allocator, pipeline cache, command
    /// pool and buffers. No other thread may submit to that queue while a
    /// matmip call runs.
    ///
    /// # Safety
    /// The handles are live, `device` was created from `physical_device` of
    /// `instance` with `queue_family` holding at least `queue_index + 1`
    /// queues, and `get_instance_proc_addr` is the loader's.
    pub unsafe fn from_external(
        external: &ExternalDevice,
        options: &ContextOptions,
    ) -> Result<Context> {
        let static_fn = ash::StaticFn {
            get_instance_proc_addr: external.get_instance_proc_addr,
        };
        // SAFETY: the caller's loader entry point and live handles, per the contract.
        let (entry, instance) = unsafe {
            let entry = ash::Entry::from_static_fn(static_fn);
            let instance = ash::Instance::load(entry.static_fn(), external.instance);
            (entry, instance)
        };
        let devices = device::enumerate(&instance)?;
        let (physical, mut info) = devices
            .into_iter()
            .find(|(pd, _)| *pd == external.physical_device)
            .ok_or_else(|| {
                Error::NoDevice(
                    "the engine's physical device is not one of its instance's devices".into(),
                )
            })?;
        if let Some(reason) = info.unusable_reason() {
            return Err(Error::NoDevice(format!(
                "the engine's device {} cannot run matmip: {reason}",
                info.name
            )));
        }
        // SAFETY: a physical device of `instance`.
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let family = families.get(external.queue_family as usize);
        if !family.is_some_and(|f| {
            f.queue_flags.contains(vk::QueueFlags::COMPUTE) && external.queue_index < f.queue_count
        }) {
            return Err(Error::NoDevice(format!(
                "queue {} of family {} of the engine's device {} is not a compute queue",
                external.queue_index, external.queue_family, info.name
            )));
        }
        // Only what the engine enabled may be used.
        info.storage_buffer_16bit &= external.storage_buffer_16bit;
        info.shader_float16 &= external.shader_float16;
        info.compute_queue_family = Some(external.queue_family);
        // SAFETY: `external.device` was created from `instance`, per the contract.
        let raw = unsafe { ash::Device::load(instance.fp_v1_0(), external.device) };
        let parts = Parts {
            entry,
            instance,
            messenger: None,
            raw,
            physical,
            info,
            queue_family: external.queue_family,
            queue_index: external.queue_index,
            owned: false,
        };
        Self::assemble(parts, options, ValidationLog::default())
    }

    /// The allocator and pipeline cache around a device.
    fn assemble(parts: Parts, options: &ContextOptions, log: ValidationLog) -> Result<Context> {
        let Parts {
            entry,
            instance,
            messenger,
            raw,
            physical,
            info,
            queue_family,
            queue_index,
            owned,
        } = parts;
        // SAFETY: family and index were requested at device creation.
        let queue = unsafe { raw.get_device_queue(queue_family, queue_index) };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => {
                if owned {
                    // SAFETY: nothing else was created from them yet.
                    unsafe {
                        raw.destroy_device(None);
                        if let Some((l, m)) = messenger {
                            l.destroy_debug_utils_messenger(m, None);
                        }
                        instance.destroy_instance(None);
                    }
                }
                return Err(Error::OutOfMemory {
                    what: "the allocator's first block".into(),
                    bytes: 0,
                    source: e,
                });
            }
        };
        let cache_file = options.pipeline_cache_dir.as_ref().map(|dir| {
            dir.join(format!(
                "pipelines-{:04x}-{:04x}-{}.bin",
                info.vendor_id, info.device_id, info.pipeline_cache_uuid
            ))
        });
        let initial = cache_file
            .as_deref()
            .map(pipeline_cache::read)
            .unwrap_or_default();
        let max_binding_bytes = options
            .max_binding_bytes
            .map_or(info.max_storage_buffer_range, |cap| {
                cap.min(info.max_storage_buffer_range)
            });
        let object_names = messenger
            .as_ref()
            .map(|_| ash::ext::debug_utils::Device::new(&instance, &raw));
        let mut device = Device {
            _entry: entry,
            instance,
            messenger,
            _log: log.clone(),
            object_names,
            raw,
            queue: Mutex::new(queue),
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            pipeline_cache: vk::PipelineCache::null(),
            pipeline_cache_file: None,
            info,
            max_binding_bytes,
            force_staging: options.force_staging,
            owned,
        };
        // From here `device`'s Drop cleans up on failure.
        device.pipeline_cache = create_pipeline_cache(&device.raw, &initial)?;
        if let Some(file) = cache_file {
            if file
                .parent()
                .is_some_and(|d| std::fs::create_dir_all(d).is_ok())
            {
                device.pipeline_cache_file = Some(file);
            }
        }
        Ok(Context {
            device: Arc::new(device),
            kernels: Mutex::default(),
            compile_progress: Mutex::default(),
            log,
        })
    }

    /// Whether the context runs on an engine's device ([`Context::from_external`]),
    /// whose command buffers and images callers may hand to matmip.
    pub fn is_borrowed(&self) -> bool {
        !self.device.owned
    }

    /// The chosen device.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.device.info
    }

    /// Every device the loader reports, usable or not, in enumeration order.
    pub fn list_devices(&self) -> Result<Vec<DeviceInfo>> {
        Ok(device::enumerate(&self.device.instance)?
            .into_iter()
            .map(|(_, d)| d)
            .collect())
    }

    /// The validation messages so far; keep a clone to read leak reports after drop.
    pub fn validation_log(&self) -> ValidationLog {
        self.log.clone()
    }

    /// Whether the validation layer is active on this context.
    pub fn validation_enabled(&self) -> bool {
        self.device.messenger.is_some()
    }

    /// The compute pipeline of `spec`, built once and cached.
    pub fn kernel(&self, spec: &'static KernelSpec) -> Result<Arc<Kernel>> {
        self.kernel_specialized(spec, &[])
    }

    /// The pipeline of `spec` with specialization constants (constant_id i =
    /// `constants[i]`), built once per set of constants and cached.
    pub fn kernel_specialized(
        &self,
        spec: &'static KernelSpec,
        constants: &[u32],
    ) -> Result<Arc<Kernel>> {
        let mut built = self.kernels_for(&[(spec, constants.to_vec())])?;
        built
            .pop()
            .ok_or_else(|| Error::Internal("no kernel built".into()))
    }

    /// The pipelines of `requests`, in order: those not cached yet are built
    /// in parallel (drivers compile each on the calling thread), reporting
    /// to the [`Context::on_compile`] callback as each finishes.
    pub fn kernels_for(&self, requests: &[KernelRequest]) -> Result<Vec<Arc<Kernel>>> {
        let key = |(spec, constants): &KernelRequest| (spec.name, constants.clone());
        let missing: Vec<&KernelRequest> = {
            let kernels = self.lock_kernels()?;
            let mut seen = std::collections::HashSet::new();
            requests
                .iter()
                .filter(|r| !kernels.contains_key(&key(r)) && seen.insert(key(r)))
                .collect()
        };
        if !missing.is_empty() {
            let progress = self
                .compile_progress
                .lock()
                .map_err(|_| Error::Internal("compile callback poisoned".into()))?;
            let report = |done: usize| {
                if let Some(f) = progress.as_ref() {
                    f(done, missing.len());
                }
            };
            report(0);
            let done = std::sync::atomic::AtomicUsize::new(0);
            let built: Vec<Result<Kernel>> = missing
                .par_iter()
                .map(|(spec, constants)| {
                    let kernel = Kernel::new(self.device.clone(), spec, constants);
                    report(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                    kernel
                })
                .collect();
            let mut kernels = self.lock_kernels()?;
            for (request, kernel) in missing.iter().zip(built) {
                kernels.entry(key(request)).or_insert(Arc::new(kernel?));
            }
        }
        let kernels = self.lock_kernels()?;
        requests
            .iter()
            .map(|r| {
                kernels
                    .get(&key(r))
                    .cloned()
                    .ok_or_else(|| Error::Internal(format!("kernel {} not built", r.0.name)))
            })
            .collect()
    }

    /// Sets the callback told (built, total) while pipelines that were not
    /// cached are built (the CLI's "compiling kernels" bar).
    pub fn on_compile(&self, progress: CompileProgress) -> Result<()> {
        *self
            .compile_progress
            .lock()
            .map_err(|_| Error::Internal("compile callback poisoned".into()))? = Some(progress);
        Ok(())
    }

    fn lock_kernels(&self) -> Result<std::sync::MutexGuard<'_, KernelCache>> {
        self.kernels
            .lock()
            .map_err(|_| Error::Internal("kernel cache poisoned".into()))
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        if let Ok(kernels) = self.kernels.get_mut() {
            kernels.clear();
        }
    }
}

/// The raw pieces a [`Context`] is assembled from.
struct Parts {
    entry: ash::Entry,
    instance: ash::Instance,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    raw: ash::Device,
    physical: vk::PhysicalDevice,
    info: DeviceInfo,
    queue_family: u32,
    queue_index: u32,
    owned: bool,
}

/// An engine's Vulkan device for [`Context::from_external`].
#[derive(Clone, Copy, Debug)]
pub struct ExternalDevice {
    pub get_instance_proc_addr: vk::PFN_vkGetInstanceProcAddr,
    pub instance: vk::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub device: vk::Device,
    pub queue_family: u32,
    pub queue_index: u32,
    /// The engine enabled storageBuffer16BitAccess (lets MIPNet store f16).
    pub storage_buffer_16bit: bool,
    /// The engine enabled shaderFloat16.
    pub shader_float16: bool,
}

/// Destroys the instance (and messenger) on a failure path unless released.
struct InstanceGuard {
    instance: ash::Instance,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    armed: bool,
}

impl InstanceGuard {
    fn release(
        &mut self,
    ) -> (
        ash::Instance,
        Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    ) {
        self.armed = false;
        (self.instance.clone(), self.messenger.take())
    }
}

impl Drop for InstanceGuard {
    fn drop(&mut self) {
        if !self.armed {
            return;
        }
        // SAFETY: only reached on a failure path before any device exists.
        unsafe {
            if let Some((loader, m)) = self.messenger.take() {
                loader.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

fn create_device(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    family: u32,
    info: &DeviceInfo,
) -> Result<ash::Device> {
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    // Optional features are enabled where the device has them; kernels pick
    // their paths from `DeviceInfo`.
    let mut f11 = vk::PhysicalDeviceVulkan11Features::default()
        .storage_buffer16_bit_access(info.storage_buffer_16bit);
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default().shader_float16(info.shader_float16);
    let create = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .push_next(&mut f11)
        .push_next(&mut f12);
    // SAFETY: valid physical device and create info.
    unsafe { instance.create_device(physical, &create, None) }.vk("vkCreateDevice")
}

fn create_pipeline_cache(device: &ash::Device, initial: &[u8]) -> Result<vk::PipelineCache> {
    let info = vk::PipelineCacheCreateInfo::default().initial_data(initial);
    // SAFETY: a stale or foreign blob is rejected by the driver's header check;
    // retry empty if it is refused.
    match unsafe { device.create_pipeline_cache(&info, None) } {
        Ok(c) => Ok(c),
        Err(_) if !initial.is_empty() => create_pipeline_cache(device, &[]),
        Err(result) => Err(Error::Vulkan {
            call: "vkCreatePipelineCache",
            result,
        }),
    }
}
