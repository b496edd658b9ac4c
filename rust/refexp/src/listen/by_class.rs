//! Each class's objects, found in one pass over the scene.

use crate::scene::Scene;

/// The objects of each class: `objects` grouped by class id, in increasing order within
/// each; class c's are `objects[ends[c - 1]..ends[c]]` (from 0 for the first class).
pub struct ByClass {
    objects: Vec<usize>,
    ends: Vec<usize>,
}

impl ByClass {
    pub fn of(scene: &Scene) -> ByClass {
        let classes = scene.classes();
        let mut ends = vec![0usize; scene.names().len()];
        for &c in classes {
            ends[c as usize] += 1;
        }
        let mut total = 0;
        for e in &mut ends {
            total += *e;
            *e = total;
        }
        // Filled from the last object back: each class's objects end up in increasing
        // order, and each class's entry of `ends` at its start; moved back to its end
        // below.
        let mut objects = vec![0usize; classes.len()];
        for (o, &c) in classes.iter().enumerate().rev() {
            let e = &mut ends[c as usize];
            *e -= 1;
            objects[*e] = o;
        }
        // Now ends[c] is class c's start, so its end is the next class's start.
        ends.rotate_left(1);
        if let Some(last) = ends.last_mut() {
            *last = classes.len();
        }
        ByClass { objects, ends }
    }

    pub fn class(&self, c: u32) -> &[usize] {
        let c = c as usize;
        let Some(&end) = self.ends.get(c) else {
            return &[];
        };
        let start = if c == 0 { 0 } else { self.ends[c - 1] };
        &self.objects[start..end]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::testnet::scene;

    #[test]
    fn each_class_holds_its_objects_in_order() {
        let b = [0.1, 0.1, 0.1, 0.1];
        let s = scene(&[b; 6], &["cup", "book", "cup", "plate", "book", "cup"]);
        let by = ByClass::of(&s);
        for c in 0..s.names().len() as u32 {
            let want: Vec<usize> = (0..s.len()).filter(|&o| s.class(o) == c).collect();
            assert_eq!(by.class(c), want.as_slice(), "class {c}");
        }
        assert!(by.class(7).is_empty());
    }
}
