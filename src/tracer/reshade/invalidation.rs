//! What an edit changed since the logs and values were recorded, and so which of them still
//! hold: the geometry snapshot and hit rules decide the logs, the shading inputs, the
//! materials and the lights' emissions decide the values. Where the scenes carry their
//! editor's counters ([`Scene::revisions`]) only the materials and lights whose counters
//! moved are compared; the rest (camera, settings, skips) has no counter because it also
//! changes without an edit (the viewer's fit to its viewport, a material turning a mirror).

use super::log::Entry;
use super::store::{BLOCK, Block, ValueMeta, parts_per_pixel};
use super::{MATERIAL_BITS, PrimaryCache};
use crate::scene::camera::Camera;
use crate::scene::{EditRevisions, Light, Material, RenderSettings, Scene};
use crate::scene_desc::View;
use crate::tracer::integrator::Skips;
use crate::tracer::radiance::FACTORED_LIGHTS;
use glam::Vec3;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

/// Everything a pixel's sample-0 value reads but the materials and the factored lights'
/// emissions (the geometry is compared by snapshot identity).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ShadingInputs {
    /// With the emission of the first [`FACTORED_LIGHTS`] zeroed. Only trees that shade a
    /// surface read them: a pixel whose primary ray sees the background does not.
    pub(super) lights: Vec<Light>,
    pub(super) scene: SceneInputs,
}

/// [`ShadingInputs`] but the lights.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct SceneInputs {
    pub(super) camera: Camera,
    pub(super) settings: RenderSettings,
    pub(super) skips: Skips,
    pub(super) slot_material: Vec<u32>,
    pub(super) object_smooth: Vec<bool>,
    pub(super) object_terminator_fix: Vec<bool>,
    pub(super) materials: usize,
}

impl ShadingInputs {
    pub(super) fn of(scene: &Scene, skips: Skips) -> Self {
        let lights = scene.lights.iter().enumerate();
        Self {
            scene: SceneInputs {
                camera: scene.camera,
                settings: scene.settings.clone(),
                skips,
                slot_material: scene.slot_material.clone(),
                object_smooth: scene.object_smooth.clone(),
                object_terminator_fix: scene.object_terminator_fix.clone(),
                materials: scene.materials.len(),
            },
            lights: lights
                .map(|(i, l)| {
                    if i < FACTORED_LIGHTS {
                        l.with_emission(Vec3::ZERO)
                    } else {
                        *l
                    }
                })
                .collect(),
        }
    }
}

/// The materials and lights of a scene whose edit counters ([`Scene::revisions`]) did not
/// move since the previous scene's: the same description, so their built values need no
/// comparing (a material's decoded images still do: [`Material::same_images`]).
struct Vouched<'a> {
    before: &'a EditRevisions,
    now: &'a EditRevisions,
}

impl<'a> Vouched<'a> {
    /// None unless both scenes carry counters and share their geometry and local origin
    /// (another origin moves every light without an edit).
    fn of(before: Option<&'a EditRevisions>, now: Option<&'a EditRevisions>, same_place: bool) -> Option<Self> {
        match (before, now) {
            (Some(before), Some(now)) if same_place => Some(Self { before, now }),
            _ => None,
        }
    }

    fn material(&self, i: usize) -> bool {
        same_counter(&self.before.materials, &self.now.materials, i)
    }

    fn light(&self, i: usize) -> bool {
        same_counter(&self.before.lights, &self.now.lights, i)
    }
}

fn same_counter(before: &[u64], now: &[u64], i: usize) -> bool {
    matches!((before.get(i), now.get(i)), (Some(a), Some(b)) if a == b)
}

/// Whether entry `i` of a list (a `what`) may differ between two scenes: compared unless
/// `vouched` (its edit counter did not move), which a debug build checks.
fn entry_changed<T: PartialEq>(vouched: bool, what: &str, i: usize, before: &T, now: &T) -> bool {
    if vouched {
        debug_assert!(before == now, "{what} {i} changed but its edit counter did not");
        return false;
    }
    before != now
}

/// [`entry_changed`] for material `i`: vouched for only while it also reads the same images.
fn material_changed(vouched: Option<&Vouched>, i: usize, before: &Material, now: &Material) -> bool {
    let vouched = vouched.is_some_and(|v| v.material(i)) && before.same_images(now);
    entry_changed(vouched, "material", i, before, now)
}

/// Whether the lists differ in length or `changed(i, before, now)` holds for some entry.
fn any_changed<T>(before: &[T], now: &[T], changed: impl Fn(usize, &T, &T) -> bool) -> bool {
    before.len() != now.len() || before.iter().zip(now).enumerate().any(|(i, (a, b))| changed(i, a, b))
}

/// Whether any material differs between the lists.
fn materials_changed(vouched: Option<&Vouched>, before: &[Material], now: &[Material]) -> bool {
    any_changed(before, now, |i, a, b| material_changed(vouched, i, a, b))
}

/// Whether any light differs between the lists (as [`ShadingInputs`] holds them).
fn lights_changed(vouched: Option<&Vouched>, before: &[Light], now: &[Light]) -> bool {
    any_changed(before, now, |i, a, b| {
        entry_changed(vouched.is_some_and(|v| v.light(i)), "light", i, a, b)
    })
}

impl PrimaryCache {
    /// Prepares the cache for rendering `scene` with `skips`: keeps the logs if its geometry
    /// snapshot is the one they were recorded through (and the image size is the same), else
    /// forgets them (in O(1), by moving to a new epoch); keeps the values whose inputs did not
    /// change. Returns whether the logs were kept.
    pub fn prepare(&mut self, scene: &Scene, skips: Skips) -> bool {
        let (w, h) = (scene.settings.width, scene.settings.height);
        let per_pixel = parts_per_pixel(scene.lights.len().min(FACTORED_LIGHTS));
        if self.width != w || self.height != h || self.per_pixel != per_pixel || self.blocks.is_empty() {
            self.width = w;
            self.height = h;
            self.per_pixel = per_pixel;
            let block = || Block {
                logs: vec![Entry::default(); BLOCK * BLOCK],
                values: vec![ValueMeta::default(); BLOCK * BLOCK],
                parts: vec![Vec3::ZERO; BLOCK * BLOCK * per_pixel],
            };
            let count = (w as usize).div_ceil(BLOCK) * (h as usize).div_ceil(BLOCK);
            self.blocks = (0..count).map(|_| Mutex::new(block())).collect();
            // Fresh entries carry epoch 0; the cache's starts above it.
            self.epoch = 1;
            self.geometry = None;
            self.inputs = None;
            self.recorded_camera = None;
        }
        // Cut-outs and culled faces decide hits as the geometry does.
        let kept = self.geometry.as_ref().is_some_and(|g| Arc::ptr_eq(g, &scene.geometry))
            && self.hit_filter == scene.hit_filter;
        if !kept {
            self.next_epoch();
        }
        self.geometry = Some(scene.geometry.clone());
        self.hit_filter = scene.hit_filter.clone();
        self.next_generation();
        self.last_change.resize(MATERIAL_BITS, 0);
        self.last_albedo_change.resize(MATERIAL_BITS, 0);
        let inputs = ShadingInputs::of(scene, skips);
        let same_place = kept && self.origin == scene.origin;
        let vouched = Vouched::of(self.revisions.as_deref(), scene.revisions.as_deref(), same_place);
        let vouched = vouched.as_ref();
        // The cache holds nothing recorded from this camera (every primary ray differs from
        // the logged ones), and since the last render nothing but the camera changed: a camera
        // move, or the same view again (the viewer's full render after a drag's previews).
        // Such a render records nothing; an edit of anything else (a material or light
        // slider, which re-renders many times from here) records as it traces.
        let unrecorded = self.recorded_camera.is_some_and(|c| c != inputs.scene.camera);
        let only_camera = self.inputs.as_ref().is_some_and(|(materials, prev)| {
            !materials_changed(vouched, materials, &scene.materials)
                && !lights_changed(vouched, &prev.lights, &inputs.lights)
                && prev.scene
                    == SceneInputs {
                        camera: prev.scene.camera,
                        ..inputs.scene.clone()
                    }
        });
        self.recording = !(unrecorded && only_camera) || self.record_camera_moves;
        if self.recording {
            self.recorded_camera = Some(inputs.scene.camera);
        }
        match &self.inputs {
            Some((materials, prev)) if kept && prev.scene == inputs.scene => {
                if lights_changed(vouched, &prev.lights, &inputs.lights) {
                    self.light_epoch += 1;
                }
                for (i, (a, b)) in materials.iter().zip(&scene.materials).enumerate() {
                    if !material_changed(vouched, i, a, b) {
                        continue;
                    }
                    let albedo_only = a.albedo_map.is_none()
                        && *b
                            == Material {
                                albedo: b.albedo,
                                ..a.clone()
                            };
                    let changes = if albedo_only {
                        &mut self.last_albedo_change
                    } else {
                        &mut self.last_change
                    };
                    changes[i % MATERIAL_BITS] = self.generation;
                }
            }
            // Values start at epoch 0, the cache's is 1 after its first prepare.
            _ => self.value_epoch += 1,
        }
        self.inputs = Some((scene.materials.clone(), inputs));
        self.revisions = scene.revisions.clone();
        self.origin = scene.origin;
        self.values = scene.settings.view == View::Shaded;
        self.lights = scene.lights.clone();
        self.albedos = scene.materials.iter().map(|m| m.albedo).collect();
        self.reused_hits.store(0, Ordering::Relaxed);
        self.reused_shadows.store(0, Ordering::Relaxed);
        self.reused_pixels.store(0, Ordering::Relaxed);
        kept
    }

    /// Counts a prepare; first forgets the values if a counter could wrap in it.
    pub(super) fn next_generation(&mut self) {
        if [self.generation, self.value_epoch, self.light_epoch].contains(&u32::MAX) {
            self.forget_values();
        }
        self.generation += 1;
    }

    /// Forgets every kept value and restarts the counters they are checked against (before
    /// one of them would wrap).
    pub(super) fn forget_values(&mut self) {
        for block in &self.blocks {
            if let Ok(mut b) = block.lock() {
                b.values.fill(ValueMeta::default());
            }
        }
        self.last_change.fill(0);
        self.last_albedo_change.fill(0);
        self.generation = 0;
        self.light_epoch = 0;
        // Kept values are at epoch 0 now, which never holds.
        self.value_epoch = 1;
    }

    pub(super) fn next_epoch(&mut self) {
        match self.epoch.checked_add(1) {
            Some(e) => self.epoch = e,
            None => {
                // After 4 billion geometry edits, really clear so an old epoch cannot return.
                for block in &self.blocks {
                    if let Ok(mut b) = block.lock() {
                        b.logs.fill(Entry::default());
                    }
                }
                self.epoch = 1;
            }
        }
    }
}
