//! Ray/sphere hit distances against an f64 reference over distance/radius 10..1e6 and
//! radius 1e-6..1e6, from outside and from points on the surface (spawned secondary rays).

use super::common::{Rng, quantile, record};
use glam::{DVec3, Vec3};
use glint::accel::sphere::{intersect_sphere, sphere_hit_point};
use glint::math::float::offset_ray_origin;
use serde_json::json;

/// The reference roots of |o + t d - c| = r for the f32 inputs, in f64 (closest-approach form).
fn reference(o: Vec3, d: Vec3, c: Vec3, r: f32) -> Option<(f64, f64, f64)> {
    let (o, d, c, r) = (o.as_dvec3(), d.as_dvec3(), c.as_dvec3(), r as f64);
    let a = d.length_squared();
    let f = o - c;
    let b = f.dot(d);
    let l = f - (b / a) * d;
    let disc = r * r - l.length_squared();
    if disc < 0.0 {
        return None;
    }
    let s = (a * disc).sqrt();
    let q = -(b + s.copysign(b));
    let (t0, t1) = ((f.length_squared() - r * r) / q, q / a);
    // Margin of the hit in units of r^2: how far from grazing the ray is.
    Some((t0.min(t1), t0.max(t1), disc / (r * r)))
}

/// How far a missing ray passes outside the sphere, `(|l|^2 - r^2) / r^2`.
fn miss_margin(o: Vec3, d: Vec3, c: Vec3, r: f32) -> f64 {
    let (o, d, c, r) = (o.as_dvec3(), d.as_dvec3(), c.as_dvec3(), r as f64);
    let f = o - c;
    let l = f - (f.dot(d) / d.length_squared()) * d;
    (l.length_squared() - r * r) / (r * r)
}

/// Rays closer to grazing than this (in units of r^2 of |l|^2 - r^2) may go either way: the
/// f32 inputs themselves (direction rounded to 2^-24) cannot decide them.
const MARGIN: f64 = 1e-5;

fn ulp_err(t: f32, reference: f64) -> f64 {
    let ulp = (reference.abs() as f32).next_up() as f64 - reference.abs();
    (t as f64 - reference).abs() / ulp.max(f64::MIN_POSITIVE)
}

#[test]
fn sphere_precision_against_f64() {
    let ratios = [10.0f64, 1e2, 1e3, 1e4, 1e5, 1e6];
    let radii = [1e-6f32, 1e-3, 1.0, 1e3, 1e6];
    let per_case = 4000;
    let mut rng = Rng::new(1);
    let mut rows = Vec::new();
    let (mut all_miss, mut all_false_hit, mut all_inner_miss, mut worst_p99) = (0u64, 0u64, 0u64, 0f64);
    for &k in &ratios {
        for &r in &radii {
            let mut errs = Vec::with_capacity(per_case);
            let (mut false_miss, mut false_hit, mut inner_miss, mut inner_n) = (0u64, 0u64, 0u64, 0u64);
            let mut inner_errs = Vec::new();
            for _ in 0..per_case {
                // Camera-like origin near the world origin, sphere k radii away.
                let o = (rng.in_ball() * r as f64).as_vec3();
                let c = (rng.dir() * k * r as f64).as_vec3();
                // Aim at a random point of the sphere's ball: mostly hits, some grazing.
                let target = c.as_dvec3() + rng.in_ball() * r as f64 * 1.02;
                let d = (target - o.as_dvec3()).normalize().as_vec3();
                let got = intersect_sphere(o, d, c, r, f32::INFINITY);
                match (reference(o, d, c, r), got) {
                    (Some((t0, _, margin)), None) if t0 > 0.0 && margin > MARGIN => false_miss += 1,
                    (Some((t0, _, _)), Some(t)) if t0 > 0.0 => errs.push(ulp_err(t, t0)),
                    (None, Some(_)) if miss_margin(o, d, c, r) > MARGIN => false_hit += 1,
                    _ => {}
                }
                // A secondary ray leaving the hit point into the sphere (as refraction does):
                // it must find the far side, at the chord length.
                if let Some(t) = got {
                    let (p, err, n) = sphere_hit_point(o, d, t, c, r);
                    let w = (rng.dir() - n.as_dvec3() * 1.0001).normalize();
                    let w = if w.dot(n.as_dvec3()) < 0.0 { w } else { -w };
                    let w = w.as_vec3();
                    let po = offset_ray_origin(p, err, n, w);
                    inner_n += 1;
                    match (reference(po, w, c, r), intersect_sphere(po, w, c, r, f32::INFINITY)) {
                        (Some((_, t1, _)), None) if t1 > 0.0 => inner_miss += 1,
                        (Some((_, t1, _)), Some(t)) if t1 > 0.0 => inner_errs.push(ulp_err(t, t1)),
                        _ => {}
                    }
                }
            }
            let n = errs.len();
            let p99 = quantile(&mut errs, 0.99);
            let max = errs.last().copied().unwrap_or(0.0);
            let inner_p99 = quantile(&mut inner_errs, 0.99);
            worst_p99 = worst_p99.max(p99);
            all_miss += false_miss;
            all_false_hit += false_hit;
            all_inner_miss += inner_miss;
            rows.push(json!({
                "distance_over_radius": k, "radius": r, "hits": n,
                "p99_ulps": p99, "max_ulps": max, "false_misses": false_miss, "false_hits": false_hit,
                "inner_rays": inner_n, "inner_false_misses": inner_miss, "inner_p99_ulps": inner_p99,
            }));
        }
    }
    record(
        "sphere_precision",
        json!({
            "false_misses": all_miss, "false_hits": all_false_hit, "inner_false_misses": all_inner_miss,
            "worst_p99_ulps": worst_p99, "grazing_margin_r2": MARGIN, "cases": rows,
        }),
    );
    assert_eq!(
        all_miss, 0,
        "rays the f64 reference hits (margin > 1e-5 r^2) were missed"
    );
    assert_eq!(
        all_false_hit, 0,
        "rays the f64 reference misses (margin > 1e-5 r^2) were hit"
    );
    assert_eq!(all_inner_miss, 0, "rays leaving the surface inward missed the far side");
    assert!(worst_p99 <= 6.0, "p99 hit distance error {worst_p99} ulps");
}

/// Grazing chords: rays spawned on the surface, leaving into the sphere almost tangentially,
/// must still find the far side (a refracted ray near the critical angle does this).
#[test]
fn sphere_grazing_chords_are_found() {
    let mut missed = 0;
    let mut total = 0;
    let mut worst_rel = 0f64;
    for &r in &[1e-3f32, 1.0, 1e3] {
        let c = Vec3::new(0.3, -0.2, 0.1) * r;
        for k in 0..400 {
            // Angle below the tangent plane from 1e-1 down to 1e-6 radians.
            let a = 10f64.powf(-1.0 - 5.0 * k as f64 / 399.0);
            let n = DVec3::new(0.6, 0.8, 0.0);
            let tangent = DVec3::new(-0.8, 0.6, 0.0);
            let (p, err, ng) = sphere_hit_point(c + (n * 5.0 * r as f64).as_vec3(), (-n).as_vec3(), 4.0 * r, c, r);
            let w = (tangent * a.cos() - n * a.sin()).as_vec3();
            let po = offset_ray_origin(p, err, ng, w);
            total += 1;
            let Some((_, t1, _)) = reference(po, w, c, r) else {
                continue;
            };
            match intersect_sphere(po, w, c, r, f32::INFINITY) {
                Some(t) => worst_rel = worst_rel.max((t as f64 - t1).abs() / t1),
                None if t1 > 1e-6 * r as f64 => missed += 1,
                None => {}
            }
        }
    }
    record(
        "sphere_grazing_chords",
        json!({"rays": total, "missed": missed, "worst_relative_error": worst_rel}),
    );
    assert_eq!(missed, 0, "grazing chords missed");
}
