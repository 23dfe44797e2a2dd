//! The log's format, replay, and the kept values' invalidation.

use super::log::*;
use super::recorder::*;
use super::store::*;
use super::*;
use crate::math::Ray;
use crate::scene::{Hit, PrimRef};
use crate::tracer::integrator::RayRecorder;
use crate::tracer::radiance::{FACTORED_LIGHTS, PrimaryRadiance, Radiance};
use glam::Vec3;

#[test]
fn ops_round_trip_hits() {
    for hit in [
        None,
        Some(Hit {
            t: 1.5,
            prim: PrimRef::Triangle(12345),
            b1: 0.25,
            b2: 0.5,
        }),
        Some(Hit {
            t: 0.1,
            prim: PrimRef::Sphere(7),
            b1: 0.0,
            b2: 0.0,
        }),
    ] {
        let op = Op::from_hit(4, hit).expect("encodable");
        assert_eq!(op.hit(), hit);
        let (words, len) = op.words();
        assert_eq!(len, 3);
        assert_eq!(Op::read(&words, 0), Some((op, 3)), "round trip through the log's words");
    }
    for blocked in [false, true] {
        let op = Op::shadow(8, blocked);
        let (words, len) = op.words();
        assert_eq!(len, 1, "a shadow ray is one word");
        assert_eq!(Op::read(&words[..1], 0), Some((op, 1)));
    }
    assert_eq!(Op::read(&[4 | TAG_HIT, 0], 0), None, "a hit cut short is not read");
    let huge = Hit {
        t: 1.0,
        prim: PrimRef::Triangle(SPHERE),
        b1: 0.0,
        b2: 0.0,
    };
    assert!(Op::from_hit(1, Some(huge)).is_none(), "unencodable hits are not logged");
}

#[test]
fn keys_tell_rays_and_kinds_apart() {
    let r = Ray::new(Vec3::new(0.0, 1.0, 2.0), Vec3::new(0.0, 0.0, -1.0));
    let nudged = Ray::new(Vec3::new(0.0, 1.0, f32::from_bits(2.0f32.to_bits() + 1)), r.d);
    assert_eq!(log_key(&r, CLOSEST), log_key(&r, CLOSEST));
    assert_ne!(log_key(&r, CLOSEST), log_key(&nudged, CLOSEST));
    assert_ne!(log_key(&r, CLOSEST), log_key(&r, 3.0f32.to_bits()));
    assert_ne!(log_key(&r, 3.0f32.to_bits()), log_key(&r, 3.5f32.to_bits()));
}

/// Every ray and kind word one or two bit flips away from a ray gets its own logged key
/// (62 bits): all 224 single flips and all 25k pairs of flips give distinct keys.
#[test]
fn keys_of_nearby_rays_are_all_distinct() {
    let words = |r: &Ray, e: u32| {
        [r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z]
            .map(f32::to_bits)
            .into_iter()
            .chain([e])
            .collect::<Vec<_>>()
    };
    let key_of = |w: &[u32]| {
        let f = |k: usize| f32::from_bits(w[k]);
        log_key(
            &Ray::new(Vec3::new(f(0), f(1), f(2)), Vec3::new(f(3), f(4), f(5))),
            w[6],
        )
    };
    let base = words(
        &Ray::new(Vec3::new(0.5, 1.25, -3.0), Vec3::new(0.0, -0.6, 0.8)),
        CLOSEST,
    );
    let flip = |w: &mut Vec<u32>, bit: usize| w[bit / 32] ^= 1 << (bit % 32);
    let mut keys = std::collections::HashSet::new();
    assert!(keys.insert(key_of(&base)));
    for a in 0..224 {
        let mut w = base.clone();
        flip(&mut w, a);
        assert!(keys.insert(key_of(&w)), "flip {a}");
        for b in a + 1..224 {
            let mut w2 = w.clone();
            flip(&mut w2, b);
            assert!(keys.insert(key_of(&w2)), "flips {a} and {b}");
        }
    }
}

/// A replay answers only while the asked rays match the log, then logs the new tree.
#[test]
fn replay_stops_at_the_first_different_ray() {
    let a = Ray::new(Vec3::ZERO, Vec3::X);
    let b = Ray::new(Vec3::ZERO, Vec3::Y);
    let c = Ray::new(Vec3::ZERO, Vec3::Z);
    let hit = |t| {
        Some(Hit {
            t,
            prim: PrimRef::Sphere(0),
            b1: 0.0,
            b2: 0.0,
        })
    };
    fn tree<'a>(ops: &'a mut Vec<u64>, reused: &'a mut Reuse) -> CachedTree<'a> {
        CachedTree {
            keep: None,
            materials: 0,
            secondary: 0,
            primary: None,
            ops,
            cursor: 0,
            diverged: false,
            reused,
        }
    }
    let mut ops = Vec::new();
    let mut reused = Reuse::default();
    {
        let mut t = tree(&mut ops, &mut reused);
        assert_eq!(t.intersect(&a, 0, || hit(1.0)), hit(1.0));
        assert!(t.occluded(&b, 2.0, 0, 0, || true));
        assert_eq!(t.intersect(&c, 1, || None), None);
    }
    assert_eq!(ops.len(), 3 + 1 + 3, "two closest hits and a shadow ray");
    {
        let mut t = tree(&mut ops, &mut reused);
        // Answered from the log: the closures would give other answers.
        assert_eq!(t.intersect(&a, 0, || hit(9.0)), hit(1.0));
        assert!(t.occluded(&b, 2.0, 0, 0, || false));
        // A different ray from here: traced, and the log is rewritten from this point.
        assert_eq!(t.intersect(&b, 1, || hit(3.0)), hit(3.0));
    }
    assert_eq!((reused.hits, reused.shadow_rays), (1, 1));
    assert_eq!(ops.len(), 3 + 1 + 3);
    {
        let mut t = tree(&mut ops, &mut reused);
        assert_eq!(t.intersect(&a, 0, || None), hit(1.0));
        assert!(!t.occluded(&b, 2.5, 0, 0, || false), "another t_max is another ray");
        // A shadow ray in a shadow ray's place: the rest of the log still answers.
        assert_eq!(t.intersect(&b, 1, || None), hit(3.0));
    }
    assert_eq!(ops.len(), 3 + 1 + 3, "the shadow op replaced in place");
    let mut t = tree(&mut ops, &mut reused);
    assert_eq!(t.intersect(&a, 0, || None), hit(1.0));
    assert!(!t.occluded(&b, 2.5, 0, 0, || true), "the replaced result is answered");
    assert_eq!(t.intersect(&b, 1, || None), hit(3.0));
}

/// A kept value holds while its value epoch is current and none of its materials changed
/// after it was computed, and re-resolves under the new emissions.
#[test]
fn kept_values_follow_their_materials_and_the_emissions() {
    let light = |e: f32| Light::Directional {
        direction: Vec3::NEG_Y,
        irradiance: Vec3::splat(e),
    };
    let mut cache = one_pixel_cache(light(1.0));
    let mut value = Radiance::constant(Vec3::splat(0.5));
    value.add_light(0, Vec3::new(1.0, 2.0, 3.0), Vec3::ONE);
    let value = PrimaryRadiance::unfactored(value);
    let mut row = cache.read_row(0, 0, 1, 1);
    assert_eq!(row.kept_value(0), None, "nothing kept yet");
    {
        let mut t = row.recorder(0).expect("traced");
        t.material(3);
        t.material(67);
        t.keep_value(&value);
    }
    cache.write_row(row);
    // The next render, under another emission.
    cache.generation = 2;
    cache.lights = vec![light(2.0)];
    assert_eq!(
        kept(&cache),
        Some(Vec3::new(2.5, 4.5, 6.5)),
        "re-resolved under the new emission"
    );
    cache.last_change[5] = 2;
    assert!(kept(&cache).is_some(), "another material changed");
    cache.light_epoch = 1;
    assert_eq!(kept(&cache), None, "a light moved, and this tree shaded a surface");
    cache.light_epoch = 0;
    cache.last_change[67 % MATERIAL_BITS] = 2;
    assert_eq!(
        kept(&cache),
        None,
        "its material (bit 3, shared with material 67) changed"
    );
    cache.last_change[3] = 0;
    cache.value_epoch = 2;
    assert_eq!(kept(&cache), None, "another value epoch");
    assert_eq!(cache.reused().pixels, 2);
    cache.value_epoch = 1;
    cache.values = false;
    assert_eq!(kept(&cache), None, "values off");
}

/// A cache of one pixel and one directional light, after its first prepare.
fn one_pixel_cache(light: Light) -> PrimaryCache {
    PrimaryCache {
        width: 1,
        height: 1,
        blocks: vec![Mutex::new(Block {
            logs: vec![Entry::default(); BLOCK * BLOCK],
            values: vec![ValueMeta::default(); BLOCK * BLOCK],
            parts: vec![Vec3::ZERO; BLOCK * BLOCK * parts_per_pixel(1)],
        })],
        epoch: 1,
        values: true,
        per_pixel: parts_per_pixel(1),
        value_epoch: 1,
        generation: 1,
        lights: vec![light],
        albedos: vec![Vec3::ONE; 4],
        last_change: vec![0; MATERIAL_BITS],
        last_albedo_change: vec![0; MATERIAL_BITS],
        recording: true,
        ..PrimaryCache::default()
    }
}

/// The pixel's kept value, if it holds.
fn kept(cache: &PrimaryCache) -> Option<Vec3> {
    let mut row = cache.read_row(0, 0, 1, 1);
    let v = row.kept_value(0);
    assert_eq!(row.recorder(0).is_none(), v.is_some(), "a kept pixel is not traced");
    cache.write_row(row);
    v
}

/// Before a counter wraps, every value is forgotten (a wrapped counter could make an old
/// value look current).
#[test]
fn values_are_forgotten_before_a_counter_wraps() {
    let sun = Light::Directional {
        direction: Vec3::NEG_Y,
        irradiance: Vec3::ONE,
    };
    for counter in 0..3 {
        let mut cache = one_pixel_cache(sun);
        let mut row = cache.read_row(0, 0, 1, 1);
        row.recorder(0)
            .expect("traced")
            .keep_value(&PrimaryRadiance::unfactored(Radiance::constant(Vec3::ONE)));
        cache.write_row(row);
        cache.next_generation();
        assert_eq!(kept(&cache), Some(Vec3::ONE), "an ordinary prepare keeps it");
        let near_wrap = [&mut cache.generation, &mut cache.value_epoch, &mut cache.light_epoch];
        *near_wrap.into_iter().nth(counter).expect("counter") = u32::MAX;
        let (values, lights) = (cache.value_epoch, cache.light_epoch);
        cache.next_generation();
        assert_eq!(kept(&cache), None, "counter {counter} at its maximum");
        assert_eq!(cache.generation, 1);
        assert!(cache.value_epoch == 1 && cache.light_epoch == 0, "{values} {lights}");
    }
}

/// A factored primary hit's value holds through an edit of its material's albedo, and is
/// re-resolved with the new albedo, unless the tree shades that material again or the
/// value was not factored; any other edit of the material re-shades it.
#[test]
fn albedo_edits_re_resolve_factored_primary_hits() {
    let sun = Light::Directional {
        direction: Vec3::NEG_Y,
        irradiance: Vec3::splat(2.0),
    };
    let mut rest = Radiance::constant(Vec3::splat(0.5));
    rest.add_light(0, Vec3::new(1.0, 0.0, 0.0), Vec3::ONE);
    let mut diffuse = [0.0; FACTORED_LIGHTS];
    diffuse[0] = 0.25;
    let traced = |factored: bool, materials: &[u32]| {
        let cache = one_pixel_cache(sun);
        let mut row = cache.read_row(0, 0, 1, 1);
        {
            let mut t = row.recorder(0).expect("traced");
            for &m in materials {
                t.material(m);
            }
            t.keep_value(&PrimaryRadiance {
                rest,
                diffuse,
                albedo: Vec3::ONE,
                factored,
            });
        }
        cache.write_row(row);
        let mut cache = cache;
        // The next render: material 3's albedo changed.
        cache.generation = 2;
        cache.albedos[3] = Vec3::new(4.0, 8.0, 0.0);
        cache.last_albedo_change[3] = 2;
        cache
    };
    let mut cache = traced(true, &[3, 1]);
    // 0.5 + ((4, 8, 0) * 0.25 + (1, 0, 0)) * 2.
    assert_eq!(kept(&cache), Some(Vec3::new(4.5, 4.5, 0.5)), "re-resolved");
    cache.last_change[3] = 2;
    assert_eq!(kept(&cache), None, "another change to the material");
    let cache = traced(true, &[3, 1, 3]);
    assert_eq!(kept(&cache), None, "the material is also seen in a reflection");
    let cache = traced(false, &[3]);
    assert_eq!(kept(&cache), None, "not factored");
    let mut cache = traced(true, &[1, 3]);
    assert_eq!(kept(&cache), None, "the material is not the primary one");
    cache.last_albedo_change[3] = 0;
    cache.last_albedo_change[1] = 2;
    assert_eq!(
        kept(&cache).map(|v| v.x),
        Some(0.5 + (0.25 + 1.0) * 2.0),
        "the primary material's albedo, which did not change"
    );
}
