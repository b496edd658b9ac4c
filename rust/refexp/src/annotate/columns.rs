//! Annotated rows laid out column by column as Arrow lays them out, so that the Python side
//! hands them to pyarrow without copying the strings (see `refexp.annotate`).

use super::Annotated;
use crate::error::{input_err, Result};

/// Strings laid out as Arrow lays them out: UTF-8 bytes, `len + 1` 32-bit offsets, and a
/// validity flag per row (false: null).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StrColumn {
    pub data: Vec<u8>,
    pub offsets: Vec<i32>,
    pub valid: Vec<bool>,
}

impl StrColumn {
    /// Appends a string, or a null; an error when the column's bytes would pass Arrow's
    /// 32-bit offsets (2 GiB).
    pub fn push(&mut self, s: Option<&str>) -> Result<()> {
        self.push_within(s, i32::MAX as usize)
    }

    /// [`StrColumn::push`] with a column limit of `limit` bytes (nothing is appended when the
    /// string would pass it).
    fn push_within(&mut self, s: Option<&str>, limit: usize) -> Result<()> {
        let text = s.unwrap_or("");
        let end = self.data.len() + text.len();
        if end > limit {
            return Err(input_err!(
                "a column of the annotation would hold more than {limit} bytes of text (Arrow's \
                 32-bit offsets): annotate fewer lines per call"
            ));
        }
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.valid.push(s.is_some());
        self.data.extend_from_slice(text.as_bytes());
        // `end <= limit <= i32::MAX`, so the offset fits.
        self.offsets.push(end as i32);
        Ok(())
    }

    /// Whether any row is null.
    pub fn has_nulls(&self) -> bool {
        self.valid.iter().any(|v| !v)
    }
}

/// Annotated scenes' rows, column by column, laid out for Arrow (see `refexp.annotate`).
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    pub scene_id: StrColumn,
    pub image: StrColumn,
    /// (width, height) per row, and whether the row has one.
    pub image_size: Vec<f32>,
    pub image_size_valid: Vec<bool>,
    pub object: Vec<i32>,
    pub object_id: StrColumn,
    pub label: StrColumn,
    pub boxes: Vec<f32>,
    pub text: StrColumn,
    pub form: StrColumn,
    pub relation_values: StrColumn,
    /// Per row, into `relation_values` (`rows + 1` entries).
    pub relation_offsets: Vec<i32>,
    /// The (first) reference's index, -1 for none.
    pub reference: Vec<i64>,
    pub unique: Vec<bool>,
    /// The soft listener's lead, NaN for none.
    pub lead: Vec<f32>,
}

impl Default for Columns {
    fn default() -> Self {
        Columns {
            scene_id: StrColumn::default(),
            image: StrColumn::default(),
            image_size: Vec::new(),
            image_size_valid: Vec::new(),
            object: Vec::new(),
            object_id: StrColumn::default(),
            label: StrColumn::default(),
            boxes: Vec::new(),
            text: StrColumn::default(),
            form: StrColumn::default(),
            relation_values: StrColumn::default(),
            relation_offsets: vec![0],
            reference: Vec::new(),
            unique: Vec::new(),
            lead: Vec::new(),
        }
    }
}

impl Columns {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.object.len()
    }

    /// Appends a scene's rows.
    pub fn add(&mut self, a: &Annotated) -> Result<()> {
        let too_many = || input_err!("too many rows for one annotation call (over 2^31)");
        for e in &a.expressions {
            self.scene_id.push(Some(&a.id))?;
            self.image.push(a.image.as_deref())?;
            let (w, h) = a.image_size.unwrap_or((f32::NAN, f32::NAN));
            self.image_size.extend([w, h]);
            self.image_size_valid.push(a.image_size.is_some());
            self.object
                .push(i32::try_from(e.target).map_err(|_| too_many())?);
            let oid = a.object_ids.as_ref().map(|ids| ids[e.target].as_str());
            self.object_id.push(oid)?;
            self.label.push(Some(a.scene.label(e.target)))?;
            self.boxes.extend_from_slice(&a.boxes[e.target]);
            self.text.push(Some(&e.text))?;
            self.form.push(Some(e.form.name()))?;
            for r in &e.relations {
                self.relation_values.push(Some(r.key()))?;
            }
            let said = self.relation_values.offsets.len().saturating_sub(1);
            self.relation_offsets
                .push(i32::try_from(said).map_err(|_| too_many())?);
            self.reference
                .push(e.reference.map_or(-1, |r| i64::try_from(r).unwrap_or(-1)));
            self.unique.push(e.unique);
            self.lead.push(e.lead.unwrap_or(f32::NAN));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_laid_out_with_nulls_and_never_overflow() {
        let mut c = StrColumn::default();
        c.push(Some("cup")).unwrap();
        c.push(None).unwrap();
        c.push(Some("book")).unwrap();
        assert_eq!(c.data, b"cupbook");
        assert_eq!(c.offsets, vec![0, 3, 3, 7]);
        assert_eq!(c.valid, vec![true, false, true]);
        assert!(c.has_nulls());
        // Past the limit: an error, and the column unchanged (no saturated offset).
        let before = c.clone();
        let err = c.push_within(Some("plate"), 10).unwrap_err();
        assert!(err.to_string().contains("more than 10 bytes"), "{err}");
        assert_eq!(c, before);
    }
}
