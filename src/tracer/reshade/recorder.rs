//! The recorder: answers one sample's rays from its log while they match, traces and logs the
//! rest, and keeps the sample's value ([`RayRecorder`], the integrator's side of the contract).

use super::log::{BLOCKED, CLOSEST, Op, TAG_HIT, TAG_MASK, log_key};
use super::store::{NO_PRIMARY, RowEntries};
use super::{MATERIAL_BITS, MAX_LOGGED_WORDS, Reuse};
use crate::math::Ray;
use crate::scene::Hit;
use crate::tracer::integrator::RayRecorder;
use crate::tracer::radiance::PrimaryRadiance;
use glam::Vec3;

impl RowEntries {
    /// The recorder for pixel `x`'s sample 0 (None if `x` is not in the span, or its value
    /// is kept).
    pub fn recorder(&mut self, x: u32) -> Option<CachedTree<'_>> {
        let i = self.index(x)?;
        if self.kept[i].is_some() {
            return None;
        }
        if self.values && self.fresh.capacity() == 0 {
            // Once a span, sized for every pixel of it (it is usually all or none).
            self.fresh.reserve(self.entries.len());
            self.fresh_parts.reserve(self.entries.len() * self.per_pixel);
        }
        let entry = &mut self.entries[i];
        if entry.epoch != self.epoch {
            entry.ops.clear();
            entry.epoch = self.epoch;
        }
        Some(CachedTree {
            keep: self.values.then_some(Keep {
                index: i as u32,
                lights: self.lights,
                fresh: &mut self.fresh,
                parts: &mut self.fresh_parts,
            }),
            materials: 0,
            secondary: 0,
            primary: None,
            ops: &mut entry.ops,
            cursor: 0,
            diverged: false,
            reused: &mut self.reused,
        })
    }
}

/// A value traced in a span: its index in the span and what its [`ValueMeta`] records.
pub(super) struct Fresh {
    pub(super) index: u32,
    pub(super) primary: u32,
    pub(super) materials: u64,
    pub(super) secondary: u64,
}

/// Where a traced value goes in its span.
pub(super) struct Keep<'a> {
    pub(super) index: u32,
    /// Factored lights (the value takes `parts_per_pixel(lights)` parts).
    pub(super) lights: usize,
    pub(super) fresh: &'a mut Vec<Fresh>,
    pub(super) parts: &'a mut Vec<Vec3>,
}

/// Answers one sample's rays from its log while they match it, traces (and logs) the rest;
/// keeps its value.
pub struct CachedTree<'a> {
    /// Where the value goes (None when values are not kept: views other than shaded).
    pub(super) keep: Option<Keep<'a>>,
    /// Materials shaded so far by this trace; the same after the primary hit; the primary
    /// hit's material.
    pub(super) materials: u64,
    pub(super) secondary: u64,
    pub(super) primary: Option<u32>,
    pub(super) ops: &'a mut Vec<u64>,
    /// The word the next op starts at.
    pub(super) cursor: usize,
    pub(super) diverged: bool,
    pub(super) reused: &'a mut Reuse,
}

impl CachedTree<'_> {
    /// Whether this sample's value is kept (and [`CachedTree::keep_value`] should be called).
    pub fn keeps_values(&self) -> bool {
        self.keep.is_some()
    }

    /// Keeps `value`, this trace's result.
    #[inline]
    pub fn keep_value(&mut self, value: &PrimaryRadiance) {
        if let Some(k) = &mut self.keep {
            let primary = self.primary.filter(|_| value.factored).unwrap_or(NO_PRIMARY);
            k.fresh.push(Fresh {
                index: k.index,
                primary,
                materials: self.materials,
                secondary: self.secondary,
            });
            let lights = k.lights;
            k.parts.push(value.rest.base);
            k.parts.extend(&value.rest.per_light[..lights]);
            k.parts.extend(value.diffuse[..lights].chunks(3).map(|d| {
                let mut packed = [0.0; 3];
                packed[..d.len()].copy_from_slice(d);
                Vec3::from(packed)
            }));
        }
    }

    /// The logged op for `key` at the current position, if the tree has not diverged.
    #[inline]
    pub(super) fn replay(&mut self, key: u64, shadow: bool) -> Option<Op> {
        if self.diverged {
            return None;
        }
        match Op::read(self.ops, self.cursor) {
            Some((op, len)) if op.key == key && op.is_shadow() == shadow => {
                self.cursor += len;
                Some(op)
            }
            // Another shadow ray in a shadow ray's place (a light moved): the tree's shape
            // does not depend on shadow results, so the rest of the log still applies; this
            // op is overwritten by `log` (with one of the same length).
            Some((op, _)) if shadow && op.is_shadow() => None,
            // From here on the tree differs from the logged one: log it anew.
            _ => {
                self.diverged = true;
                self.ops.truncate(self.cursor);
                None
            }
        }
    }

    /// Logs a traced op at the current position (overwriting a replaced shadow op).
    #[inline]
    pub(super) fn log(&mut self, op: Option<Op>) {
        let Some(op) = op else {
            // Not encodable: the log stops here, the rest of the tree is traced.
            self.diverged = true;
            self.ops.truncate(self.cursor);
            return;
        };
        let (words, len) = op.words();
        if self.cursor < self.ops.len() {
            // Only ever a shadow op over the shadow op `replay` let through, but a log is
            // never read past a mismatched length.
            if len == 1 && self.ops[self.cursor] & TAG_MASK != TAG_HIT {
                self.ops[self.cursor] = words[0];
                self.cursor += 1;
                return;
            }
            self.diverged = true;
            self.ops.truncate(self.cursor);
        }
        if self.ops.len() + len <= MAX_LOGGED_WORDS {
            self.ops.extend_from_slice(&words[..len]);
            self.cursor += len;
        }
    }
}

impl RayRecorder for CachedTree<'_> {
    const ACTIVE: bool = false;

    #[inline]
    fn intersect(&mut self, ray: &Ray, _depth: u32, trace: impl FnOnce() -> Option<Hit>) -> Option<Hit> {
        let key = log_key(ray, CLOSEST);
        if let Some(op) = self.replay(key, false) {
            self.reused.hits += 1;
            return op.hit();
        }
        let hit = trace();
        self.log(Op::from_hit(key, hit));
        hit
    }

    #[inline]
    fn occluded(&mut self, ray: &Ray, t_max: f32, _light: usize, _depth: u32, trace: impl FnOnce() -> bool) -> bool {
        let key = log_key(ray, t_max.to_bits());
        if let Some(op) = self.replay(key, true) {
            self.reused.shadow_rays += 1;
            return op.prim == BLOCKED;
        }
        let blocked = trace();
        self.log(Some(Op::shadow(key, blocked)));
        blocked
    }

    #[inline]
    fn material(&mut self, index: u32) {
        let bit = 1 << (index as usize % MATERIAL_BITS);
        self.materials |= bit;
        // The first hit shaded is the primary one.
        match self.primary {
            None => self.primary = Some(index),
            Some(_) => self.secondary |= bit,
        }
    }
}
