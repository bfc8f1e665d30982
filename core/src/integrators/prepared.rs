//! [`Prepared`]: one iteration's light-side data with the settings it was made with, and its
//! byte image (magic, JSON header with the settings and the section list, then the sections
//! each integrator writes by name).

use super::registry::{IterationData, Report};
use super::sections::{SectionInfo, SectionReader, SectionWriter};
use super::{IntegratorSettings, RenderSettings};
use crate::effects::Decision;
use crate::film::Film;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// One iteration's light-side data, ready for tiles. The settings are those after the scene
/// analysis (passes it turned off have zero budgets), so a worker renders exactly this.
pub struct Prepared {
    pub settings: RenderSettings,
    pub iteration: u32,
    pub data: Box<dyn IterationData>,
}

/// What preparing did, for summaries and `--stats-json`.
#[derive(Clone, Debug, Default)]
pub struct PrepareReport {
    pub effects: Vec<Decision>,
    pub seconds: f64,
    /// The integrator's own figures; read with [`PrepareReport::get`].
    pub integrator: Option<Arc<dyn Report>>,
}

impl PrepareReport {
    /// The integrator's figures as type `T` (e.g. `pm::PmReport`), if they are one.
    pub fn get<T: 'static>(&self) -> Option<&T> {
        self.integrator.as_deref()?.as_any().downcast_ref()
    }
}

/// Step 2 of the pipeline: the analysis and the light pass of `iteration`.
pub fn prepare(
    scene: &Scene,
    settings: &RenderSettings,
    iteration: u32,
) -> (Prepared, PrepareReport) {
    let t0 = Instant::now();
    let p = settings.integrator.prepare(scene, settings, iteration);
    let mut settings = settings.clone();
    settings.integrator = IntegratorSettings(p.integrator);
    let report = PrepareReport {
        effects: p.effects,
        seconds: t0.elapsed().as_secs_f64(),
        integrator: p.report,
    };
    let prepared = Prepared {
        settings,
        iteration,
        data: p.data,
    };
    (prepared, report)
}

#[derive(Debug, thiserror::Error)]
pub enum PreparedError {
    #[error("prepared data is malformed: {0}")]
    Malformed(String),
}

/// The header of [`Prepared::to_bytes`]: JSON, then the sections it lists.
#[derive(Serialize, Deserialize)]
struct BytesHeader {
    format: u32,
    settings: RenderSettings,
    iteration: u32,
    sections: Vec<SectionInfo>,
}

const BYTES_MAGIC: &[u8; 8] = b"PFPREP\0\x02";
const FORMAT: u32 = 2;

impl Prepared {
    /// A self-describing byte image: magic, header length (u32 LE), JSON header, then the
    /// sections. Lossless: `from_bytes` rebuilds the same data.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.bytes(true)
    }

    /// [`Prepared::to_bytes`] without the light image (light tracing's splats): what tiles
    /// need, and so what a farm worker is sent — the image is added where the light pass ran.
    pub fn to_tile_bytes(&self) -> Vec<u8> {
        self.bytes(false)
    }

    fn bytes(&self, light_image: bool) -> Vec<u8> {
        let mut w = SectionWriter::default();
        self.data.encode(&mut w, light_image);
        let header = BytesHeader {
            format: FORMAT,
            settings: self.settings.clone(),
            iteration: self.iteration,
            sections: w.infos,
        };
        let json = serde_json::to_vec(&header).expect("settings serialise");
        let mut out = Vec::with_capacity(12 + json.len() + w.body.len());
        out.extend_from_slice(BYTES_MAGIC);
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&json);
        out.extend_from_slice(&w.body);
        out
    }

    /// Rebuilds what `to_bytes` wrote, search structures included.
    pub fn from_bytes(bytes: &[u8]) -> Result<Prepared, PreparedError> {
        let bad = |m: &str| PreparedError::Malformed(m.to_string());
        if bytes.len() < 12 || &bytes[..8] != BYTES_MAGIC {
            return Err(bad("not a photonfarm prepared-data image"));
        }
        let n = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")) as usize;
        let json = bytes
            .get(12..12 + n)
            .ok_or_else(|| bad("header runs past the end"))?;
        let h: BytesHeader =
            serde_json::from_slice(json).map_err(|e| bad(&format!("header: {e}")))?;
        if h.format != FORMAT {
            return Err(bad(&format!("format {} is not {FORMAT}", h.format)));
        }
        let mut sections = SectionReader::new(h.sections, &bytes[12 + n..]).map_err(|e| bad(&e))?;
        let data = h
            .settings
            .integrator
            .decode(&h.settings, h.iteration, &mut sections)
            .map_err(|e| bad(&format!("{}: {e}", h.settings.integrator.name())))?;
        sections.finish().map_err(|e| bad(&e))?;
        Ok(Prepared {
            settings: h.settings,
            iteration: h.iteration,
            data,
        })
    }

    /// Puts what the light pass splatted (light tracing) on `film`: the splat sums, each
    /// pixel divided by spp. Nothing for integrators whose image is all tiles. False if the
    /// splat image is not the film's size (malformed prepared data).
    pub fn add_light_image(&self, film: &mut Film) -> bool {
        match self.data.light_image() {
            Some(splats) => {
                film.set_splat_scale(self.settings.spp as f64);
                film.add_splats(splats)
            }
            None => true,
        }
    }

    /// The light-side records this iteration ships, by kind, and their count: what the
    /// farm's wire figures are per.
    pub fn records(&self) -> (&'static str, usize) {
        self.data.records()
    }

    /// The merge radius of this iteration (`ppm`, `bpm`, `vcm`).
    pub fn merge_radius(&self) -> Option<f32> {
        self.data.merge_radius()
    }

    /// The iteration data as type `T` (e.g. `pm::PmData`), if it is one.
    pub fn data_as<T: 'static>(&self) -> Option<&T> {
        self.data.as_any().downcast_ref()
    }

    /// Mutable [`Prepared::data_as`].
    pub fn data_as_mut<T: 'static>(&mut self) -> Option<&mut T> {
        self.data.as_any_mut().downcast_mut()
    }
}
