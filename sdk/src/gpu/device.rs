//! Physical-device discovery, ranking and the description `matmip info` prints.

use std::ffi::CStr;

use ash::vk;

use crate::error::{Error, Result, VkContext};

/// The kind of a Vulkan device, best first (the order devices are ranked in).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceKind {
    Discrete,
    Integrated,
    Virtual,
    /// A CPU implementation (lavapipe, SwiftShader).
    Cpu,
    Other,
}

impl DeviceKind {
    fn of(t: vk::PhysicalDeviceType) -> DeviceKind {
        match t {
            vk::PhysicalDeviceType::DISCRETE_GPU => DeviceKind::Discrete,
            vk::PhysicalDeviceType::INTEGRATED_GPU => DeviceKind::Integrated,
            vk::PhysicalDeviceType::VIRTUAL_GPU => DeviceKind::Virtual,
            vk::PhysicalDeviceType::CPU => DeviceKind::Cpu,
            _ => DeviceKind::Other,
        }
    }

    /// The name `matmip info` prints.
    pub fn name(self) -> &'static str {
        match self {
            DeviceKind::Discrete => "discrete",
            DeviceKind::Integrated => "integrated",
            DeviceKind::Virtual => "virtual",
            DeviceKind::Cpu => "cpu",
            DeviceKind::Other => "other",
        }
    }
}

impl std::fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What matmip knows about one Vulkan device.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceInfo {
    /// Index in the instance's enumeration order (what `MATMIP_DEVICE=<index>` selects).
    pub index: usize,
    pub name: String,
    pub kind: DeviceKind,
    pub api_version: String,
    pub driver_name: String,
    pub driver_info: String,
    pub vendor_id: u32,
    pub device_id: u32,
    /// Hex UUID of the pipeline cache (identifies driver + device build).
    pub pipeline_cache_uuid: String,
    pub max_storage_buffer_range: u64,
    pub max_memory_allocation_size: u64,
    pub min_storage_buffer_offset_alignment: u64,
    pub max_compute_workgroup_invocations: u32,
    pub max_compute_workgroup_count: [u32; 3],
    pub max_compute_shared_memory_size: u32,
    pub max_push_constants_size: u32,
    pub subgroup_size: u32,
    /// Whether compute queues write timestamps, and the nanoseconds per tick.
    pub timestamps: bool,
    pub timestamp_period_ns: f32,
    pub shader_float16: bool,
    pub storage_buffer_16bit: bool,
    /// Index of a queue family with compute support, if any.
    #[serde(skip)]
    pub compute_queue_family: Option<u32>,
    #[serde(skip)]
    pub(crate) api_version_raw: u32,
}

impl DeviceInfo {
    /// Why this device cannot run matmip, if it cannot.
    pub fn unusable_reason(&self) -> Option<String> {
        if self.compute_queue_family.is_none() {
            return Some("no compute queue".into());
        }
        if self.api_version_raw < vk::API_VERSION_1_2 {
            return Some(format!("Vulkan {} < 1.2", self.api_version));
        }
        None
    }
}

fn c_str(bytes: &[std::ffi::c_char]) -> String {
    // SAFETY: Vulkan fixed-size strings are NUL-terminated within their array.
    let bytes: &[u8] = unsafe { std::slice::from_raw_parts(bytes.as_ptr().cast(), bytes.len()) };
    CStr::from_bytes_until_nul(bytes)
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// Describes one physical device.
pub(crate) fn describe(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    index: usize,
) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut subgroup);
    let mut f11 = vk::PhysicalDeviceVulkan11Features::default();
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut features2 = vk::PhysicalDeviceFeatures2::default()
        .push_next(&mut f11)
        .push_next(&mut f12);
    // SAFETY: `physical` was enumerated from `instance`; the chains are valid.
    let (families, api) = unsafe {
        let api = instance
            .get_physical_device_properties(physical)
            .api_version;
        if api >= vk::API_VERSION_1_2 {
            instance.get_physical_device_properties2(physical, &mut props2);
            instance.get_physical_device_features2(physical, &mut features2);
        } else {
            props2.properties = instance.get_physical_device_properties(physical);
        }
        (
            instance.get_physical_device_queue_family_properties(physical),
            api,
        )
    };
    let p = props2.properties;
    let compute = families
        .iter()
        .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE));
    let timestamps = compute.is_some_and(|i| families[i].timestamp_valid_bits > 0)
        && p.limits.timestamp_period > 0.0;
    let l = p.limits;
    DeviceInfo {
        index,
        name: c_str(&p.device_name),
        kind: DeviceKind::of(p.device_type),
        api_version: version(api),
        driver_name: c_str(&driver.driver_name),
        driver_info: c_str(&driver.driver_info),
        vendor_id: p.vendor_id,
        device_id: p.device_id,
        pipeline_cache_uuid: p
            .pipeline_cache_uuid
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect(),
        max_storage_buffer_range: l.max_storage_buffer_range as u64,
        max_memory_allocation_size: 0,
        min_storage_buffer_offset_alignment: l.min_storage_buffer_offset_alignment,
        max_compute_workgroup_invocations: l.max_compute_work_group_invocations,
        max_compute_workgroup_count: l.max_compute_work_group_count,
        max_compute_shared_memory_size: l.max_compute_shared_memory_size,
        max_push_constants_size: l.max_push_constants_size,
        subgroup_size: subgroup.subgroup_size,
        timestamps,
        timestamp_period_ns: l.timestamp_period,
        shader_float16: f12.shader_float16 == vk::TRUE,
        storage_buffer_16bit: f11.storage_buffer16_bit_access == vk::TRUE,
        compute_queue_family: compute.map(|i| i as u32),
        api_version_raw: api,
    }
}

/// Lists every device of the instance, in enumeration order.
pub(crate) fn enumerate(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    // SAFETY: a valid instance.
    let physicals =
        unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    Ok(physicals
        .into_iter()
        .enumerate()
        .map(|(i, pd)| {
            let mut info = describe(instance, pd, i);
            info.max_memory_allocation_size = max_allocation(instance, pd, info.api_version_raw);
            (pd, info)
        })
        .collect())
}

fn max_allocation(instance: &ash::Instance, physical: vk::PhysicalDevice, api: u32) -> u64 {
    if api < vk::API_VERSION_1_1 {
        return 0;
    }
    let mut m3 = vk::PhysicalDeviceMaintenance3Properties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut m3);
    // SAFETY: as in `describe`.
    unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
    m3.max_memory_allocation_size
}

/// Picks a device: `selector` (an index or a case-insensitive name fragment),
/// else the best usable one: discrete > integrated > virtual > CPU.
pub(crate) fn choose(
    devices: &[(vk::PhysicalDevice, DeviceInfo)],
    selector: Option<&str>,
) -> Result<(vk::PhysicalDevice, DeviceInfo)> {
    let listing = || {
        devices
            .iter()
            .map(|(_, d)| format!("{}: {} ({})", d.index, d.name, d.kind))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if devices.is_empty() {
        return Err(Error::NoDevice("the Vulkan loader found no physical device (is a driver such as mesa-vulkan-drivers installed?)".into()));
    }
    if let Some(sel) = selector.map(str::trim).filter(|s| !s.is_empty()) {
        let found = match sel.parse::<usize>() {
            Ok(i) => devices.iter().find(|(_, d)| d.index == i),
            Err(_) => devices
                .iter()
                .find(|(_, d)| d.name.to_lowercase().contains(&sel.to_lowercase())),
        };
        let (pd, info) = found.ok_or_else(|| {
            Error::NoDevice(format!(
                "MATMIP_DEVICE={sel} matches no device; devices: {}",
                listing()
            ))
        })?;
        if let Some(why) = info.unusable_reason() {
            return Err(Error::NoDevice(format!(
                "MATMIP_DEVICE={sel} selects {}, which is unusable: {why}",
                info.name
            )));
        }
        return Ok((*pd, info.clone()));
    }
    devices
        .iter()
        .filter(|(_, d)| d.unusable_reason().is_none())
        .min_by_key(|(_, d)| (d.kind, d.index))
        .map(|(pd, d)| (*pd, d.clone()))
        .ok_or_else(|| {
            Error::NoDevice(format!(
                "no device supports Vulkan 1.2 compute; devices: {}",
                listing()
            ))
        })
}
