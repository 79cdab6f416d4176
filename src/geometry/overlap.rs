//! Exact overlap tests between primitives and boxes, for inserting
//! primitives into grid cells.

use super::Aabb;
use glam::Vec3;

/// Triangle/box overlap by the separating axis theorem (Akenine-Möller):
/// the three box axes, the triangle normal, and the nine cross products of
/// box axes with triangle edges. Touching counts as overlapping.
pub fn triangle_box_overlap(v: [Vec3; 3], b: &Aabb) -> bool {
    let c = b.center();
    let h = 0.5 * b.extent();
    let v0 = v[0] - c;
    let v1 = v[1] - c;
    let v2 = v[2] - c;
    // Box axes: the bounding boxes must overlap.
    let tmin = v0.min(v1).min(v2);
    let tmax = v0.max(v1).max(v2);
    if tmin.cmpgt(h).any() || tmax.cmplt(-h).any() {
        return false;
    }
    let edges = [v1 - v0, v2 - v1, v0 - v2];
    // Nine edge x box-axis directions.
    for e in edges {
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let a = axis.cross(e);
            if a == Vec3::ZERO {
                continue;
            }
            let (p0, p1, p2) = (a.dot(v0), a.dot(v1), a.dot(v2));
            let r = h.dot(a.abs());
            if p0.min(p1).min(p2) > r || p0.max(p1).max(p2) < -r {
                return false;
            }
        }
    }
    // Triangle plane.
    let n = edges[0].cross(edges[1]);
    let r = h.dot(n.abs());
    let d = n.dot(v0);
    d.abs() <= r
}

/// Whether the sphere touches the box: the distance from the centre to the
/// nearest point of the box is at most the radius.
pub fn sphere_box_overlap(center: Vec3, radius: f32, b: &Aabb) -> bool {
    let nearest = center.clamp(b.min, b.max);
    (nearest - center).length_squared() <= radius * radius
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn triangle_inside_and_outside() {
        let inside = [Vec3::splat(0.2), Vec3::new(0.8, 0.2, 0.2), Vec3::new(0.2, 0.8, 0.2)];
        assert!(triangle_box_overlap(inside, &unit()));
        let far = inside.map(|p| p + Vec3::splat(5.0));
        assert!(!triangle_box_overlap(far, &unit()));
    }

    #[test]
    fn triangle_whose_box_overlaps_but_which_misses() {
        // A diagonal triangle cutting past the corner (1,1,1) outside the box.
        let t = [
            Vec3::new(2.5, 0.0, 0.0),
            Vec3::new(0.0, 2.5, 0.0),
            Vec3::new(0.0, 0.0, 2.5),
        ];
        assert!(!triangle_box_overlap(t.map(|p| p + Vec3::splat(0.5)), &unit()));
        assert!(triangle_box_overlap(t, &unit()));
    }

    #[test]
    fn triangle_spanning_the_box() {
        let big = [
            Vec3::new(-5.0, -5.0, 0.5),
            Vec3::new(5.0, -5.0, 0.5),
            Vec3::new(0.0, 5.0, 0.5),
        ];
        assert!(triangle_box_overlap(big, &unit()));
    }

    #[test]
    fn sphere_box() {
        assert!(sphere_box_overlap(Vec3::new(1.5, 0.5, 0.5), 0.6, &unit()));
        assert!(!sphere_box_overlap(Vec3::new(1.5, 1.5, 1.5), 0.8, &unit()));
        assert!(sphere_box_overlap(Vec3::new(1.5, 1.5, 1.5), 0.9, &unit()));
    }
}
