//! Named Pod sections: the body of the prepared data's byte image.
//!
//! An integrator writes its arrays by name (`"global"`, `"light_vertices"`, …) with their
//! element size and optional JSON metadata; the header lists them in order, so a reader finds
//! each by name, checks its element size against the type it asks for, and refuses data it
//! did not ask for. Bytes are little-endian as the Pod types lay them out.

use crate::photon::record::Photon;
use bytemuck::Pod;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// One section as the header describes it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SectionInfo {
    pub name: String,
    pub elem_size: u32,
    pub count: u64,
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub meta: Value,
}

/// Collects sections for encoding.
#[derive(Default)]
pub struct SectionWriter {
    pub(crate) infos: Vec<SectionInfo>,
    pub(crate) body: Vec<u8>,
}

impl SectionWriter {
    pub fn put<T: Pod>(&mut self, name: &str, data: &[T]) {
        self.put_with_meta(name, Value::Null, data);
    }

    pub fn put_with_meta<T: Pod>(&mut self, name: &str, meta: Value, data: &[T]) {
        self.infos.push(SectionInfo {
            name: name.to_string(),
            elem_size: std::mem::size_of::<T>() as u32,
            count: data.len() as u64,
            meta,
        });
        self.body.extend_from_slice(bytemuck::cast_slice(data));
    }
}

/// Sections as read, taken by name.
pub struct SectionReader {
    sections: Vec<(SectionInfo, Vec<u8>)>,
}

impl SectionReader {
    /// Splits `body` as `infos` describe it.
    pub fn new(infos: Vec<SectionInfo>, mut body: &[u8]) -> Result<SectionReader, String> {
        let mut sections = Vec::with_capacity(infos.len());
        for info in infos {
            let len = info
                .count
                .checked_mul(info.elem_size as u64)
                .filter(|&l| l <= body.len() as u64)
                .ok_or_else(|| format!("section {} runs past the end", info.name))?
                as usize;
            if sections
                .iter()
                .any(|(i, _): &(SectionInfo, _)| i.name == info.name)
            {
                return Err(format!("section {} appears twice", info.name));
            }
            sections.push((info, body[..len].to_vec()));
            body = &body[len..];
        }
        if !body.is_empty() {
            return Err("trailing bytes".into());
        }
        Ok(SectionReader { sections })
    }

    /// Takes section `name`; empty if absent.
    pub fn take<T: Pod>(&mut self, name: &str) -> Result<Vec<T>, String> {
        Ok(self
            .take_with_meta(name)?
            .map(|(_, v)| v)
            .unwrap_or_default())
    }

    /// Takes section `name` with its metadata, if present.
    pub fn take_with_meta<T: Pod>(
        &mut self,
        name: &str,
    ) -> Result<Option<(Value, Vec<T>)>, String> {
        let Some(i) = self.sections.iter().position(|(s, _)| s.name == name) else {
            return Ok(None);
        };
        let (info, bytes) = self.sections.remove(i);
        if info.elem_size as usize != std::mem::size_of::<T>() {
            return Err(format!(
                "section {name} has {}-byte elements, expected {}",
                info.elem_size,
                std::mem::size_of::<T>()
            ));
        }
        Ok(Some((info.meta, bytemuck::pod_collect_to_vec(&bytes))))
    }

    /// Takes a photon section, refusing non-finite photons.
    pub fn take_photons(&mut self, name: &str) -> Result<Vec<Photon>, String> {
        let photons: Vec<Photon> = self.take(name)?;
        if photons
            .iter()
            .any(|p| !p.position().is_finite() || !p.flux().is_finite())
        {
            return Err(format!("a photon of {name} is not finite"));
        }
        Ok(photons)
    }

    /// The names of the sections not yet taken whose name starts with `prefix`, in order.
    pub fn names_with_prefix(&self, prefix: &str) -> Vec<String> {
        self.sections
            .iter()
            .filter(|(s, _)| s.name.starts_with(prefix))
            .map(|(s, _)| s.name.clone())
            .collect()
    }

    /// Fails if a section was not taken: data the integrator does not know.
    pub fn finish(self) -> Result<(), String> {
        match self.sections.first() {
            Some((s, _)) => Err(format!("unexpected section {}", s.name)),
            None => Ok(()),
        }
    }
}
