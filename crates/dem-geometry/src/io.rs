//! Specimen files: the reloadable binary specimen file ([`Specimen::save`],
//! [`Specimen::load`]) and the output files of `dem-run prepare`
//! ([`Specimen::write_files`]: `elements.csv`, `bonds.csv`, `specimen.json`,
//! `cells.vtu`, `specimen.dem`). Every file is written atomically (temporary
//! file in the same directory, then renamed).
//!
//! # The specimen file (`.dem`), format version 2
//!
//! Version 2 (this one) added the packing option `relaxation`, the
//! interpenetration statistics over contacts in the packing statistics, and
//! the gap rule of `bond.l0_free` (`c` for a bond pair with a gap); version 1
//! files are refused (prepare the specimen again).
//!
//! All integers and floats little-endian.
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `DEMSPEC\0` |
//! | 8 | 4 | format version (`u32`, [`SPECIMEN_FORMAT_VERSION`]) |
//! | 12 | 4 | reserved, 0 |
//! | 16 | 8 | payload length in bytes (`u64`) |
//! | 24 | 4 | CRC-32 (IEEE) of the payload (`u32`) |
//! | 28 | 4 | reserved, 0 |
//! | 32 | ... | payload |
//!
//! The payload is a fixed sequence of sections, each a 16-byte zero-padded
//! ASCII name, a kind byte (0 bytes, 1 `f64`, 2 `u32`, 3 `i64`), 7 zero bytes,
//! the item count (`u64`) and the items. The first section, `meta`, is the
//! JSON of the spec, domain and packing statistics; the others are the arrays
//! of [`Elements`], [`Bonds`], [`ElementSets`] and [`CellMeshes`] in field
//! order (vectors as 3 or 4 consecutive `f64`). [`Specimen::load`] refuses a
//! wrong magic or version, a truncated or padded file, a checksum mismatch,
//! a missing or misnamed section and inconsistent content (lengths, ids,
//! offsets, non-finite values, a spec that does not validate), each with a
//! message saying which.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::GeometryError;
use crate::spec::SpecimenSpec;
use crate::specimen::{Bonds, Domain, ElementSets, Elements, NamedSet, PackingStats, Specimen};
use crate::voronoi::CellMeshes;

/// Magic bytes of the specimen file.
pub const SPECIMEN_MAGIC: [u8; 8] = *b"DEMSPEC\0";
/// Format version written by [`Specimen::save`]; [`Specimen::load`] reads only this one.
pub const SPECIMEN_FORMAT_VERSION: u32 = 3;
/// Name of the reloadable specimen file written by [`Specimen::write_files`].
pub const SPECIMEN_FILE: &str = "specimen.dem";
const HEADER_LEN: usize = 32;

/// The `meta` section of the specimen file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    format: String,
    version: u32,
    spec: SpecimenSpec,
    domain: Domain,
    packing: PackingStats,
    /// The names of the named sets, in the order of their sections.
    set_names: Vec<String>,
}

const KIND_BYTES: u8 = 0;
const KIND_F64: u8 = 1;
const KIND_U32: u8 = 2;
const KIND_I64: u8 = 3;

struct Enc {
    buf: Vec<u8>,
}

impl Enc {
    fn head(&mut self, name: &str, kind: u8, count: usize) {
        assert!(name.len() <= 16, "section name {name} longer than 16 bytes");
        let mut tag = [0u8; 16];
        tag[..name.len()].copy_from_slice(name.as_bytes());
        self.buf.extend_from_slice(&tag);
        self.buf.push(kind);
        self.buf.extend_from_slice(&[0u8; 7]);
        self.buf.extend_from_slice(&(count as u64).to_le_bytes());
    }
    fn bytes(&mut self, name: &str, b: &[u8]) {
        self.head(name, KIND_BYTES, b.len());
        self.buf.extend_from_slice(b);
    }
    fn f64s(&mut self, name: &str, v: &[f64]) {
        self.head(name, KIND_F64, v.len());
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn vec3s(&mut self, name: &str, v: &[DVec3]) {
        self.head(name, KIND_F64, 3 * v.len());
        for p in v {
            for x in p.to_array() {
                self.buf.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    fn quats(&mut self, name: &str, v: &[DQuat]) {
        self.head(name, KIND_F64, 4 * v.len());
        for q in v {
            for x in q.to_array() {
                self.buf.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    fn u32s(&mut self, name: &str, v: &[u32]) {
        self.head(name, KIND_U32, v.len());
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn i64s(&mut self, name: &str, v: &[i64]) {
        self.head(name, KIND_I64, v.len());
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
}

struct Dec<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Dec<'a> {
    fn head(&mut self, name: &str, kind: u8, width: usize) -> Result<(usize, &'a [u8]), String> {
        if self.buf.len() - self.pos < 32 {
            return Err(format!("section `{name}` missing (payload ends)"));
        }
        let h = &self.buf[self.pos..self.pos + 32];
        let end = h[..16].iter().position(|&b| b == 0).unwrap_or(16);
        let got = String::from_utf8_lossy(&h[..end]);
        if got != name {
            return Err(format!("expected section `{name}`, found `{got}`"));
        }
        if h[16] != kind {
            return Err(format!(
                "section `{name}` has kind {} (expected {kind})",
                h[16]
            ));
        }
        let count = u64::from_le_bytes(h[24..32].try_into().expect("8 bytes"));
        let bytes = usize::try_from(count)
            .ok()
            .and_then(|c| c.checked_mul(width))
            .filter(|b| *b <= self.buf.len() - self.pos - 32)
            .ok_or_else(|| format!("section `{name}` claims {count} items beyond the payload"))?;
        let data = &self.buf[self.pos + 32..self.pos + 32 + bytes];
        self.pos += 32 + bytes;
        Ok((count as usize, data))
    }
    fn bytes(&mut self, name: &str) -> Result<&'a [u8], String> {
        Ok(self.head(name, KIND_BYTES, 1)?.1)
    }
    fn f64s(&mut self, name: &str) -> Result<Vec<f64>, String> {
        let (_, d) = self.head(name, KIND_F64, 8)?;
        Ok(d.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }
    fn vec3s(&mut self, name: &str) -> Result<Vec<DVec3>, String> {
        let v = self.f64s(name)?;
        if v.len() % 3 != 0 {
            return Err(format!(
                "section `{name}`: {} floats, not a multiple of 3",
                v.len()
            ));
        }
        Ok(v.chunks_exact(3).map(DVec3::from_slice).collect())
    }
    fn quats(&mut self, name: &str) -> Result<Vec<DQuat>, String> {
        let v = self.f64s(name)?;
        if v.len() % 4 != 0 {
            return Err(format!(
                "section `{name}`: {} floats, not a multiple of 4",
                v.len()
            ));
        }
        Ok(v.chunks_exact(4).map(DQuat::from_slice).collect())
    }
    fn u32s(&mut self, name: &str) -> Result<Vec<u32>, String> {
        let (_, d) = self.head(name, KIND_U32, 4)?;
        Ok(d.chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect())
    }
    fn i64s(&mut self, name: &str) -> Result<Vec<i64>, String> {
        let (_, d) = self.head(name, KIND_I64, 8)?;
        Ok(d.chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }
}

/// Writes `path` whole or not at all ([`dem_io::write_atomic`]).
fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), GeometryError> {
    dem_io::write_atomic(path, write).map_err(|e| GeometryError::io(path, e))
}

impl Specimen {
    /// The specimen file's bytes (header + payload), see the module documentation.
    pub fn to_bytes(&self) -> Vec<u8> {
        let meta = Meta {
            format: "dem-geometry specimen".to_string(),
            version: SPECIMEN_FORMAT_VERSION,
            spec: self.spec.clone(),
            domain: self.domain.clone(),
            packing: self.packing.clone(),
            set_names: self.sets.named.iter().map(|n| n.name.clone()).collect(),
        };
        let mut e = Enc { buf: Vec::new() };
        e.bytes(
            "meta",
            &serde_json::to_vec(&meta).expect("specimen metadata serialises"),
        );
        let el = &self.elements;
        e.vec3s("el.centroid", &el.centroid);
        e.vec3s("el.sphere_centre", &el.sphere_centre);
        e.f64s("el.radius", &el.radius);
        e.f64s("el.volume", &el.volume);
        e.vec3s("el.inertia", &el.inertia);
        e.quats("el.orientation", &el.orientation);
        e.f64s("el.boundary_area", &el.boundary_area);
        let b = &self.bonds;
        e.u32s("bond.i", &b.i);
        e.u32s("bond.j", &b.j);
        e.f64s("bond.l0", &b.l0);
        e.f64s("bond.l0_free", &b.l0_free);
        e.f64s("bond.r_mean", &b.r_mean);
        e.f64s("bond.a_vorono", &b.a_vorono);
        let s = &self.sets;
        e.u32s("set.bottom", &s.bottom);
        e.u32s("set.top", &s.top);
        e.u32s("set.gauge_low", &s.gauge_low);
        e.u32s("set.gauge_high", &s.gauge_high);
        // Named by index (section names are short): the names are in `meta`.
        for (k, n) in s.named.iter().enumerate() {
            e.u32s(&format!("set.named.{k}"), &n.elements);
        }
        let c = &self.cells;
        e.vec3s("cell.vertices", &c.vertices);
        e.u32s("cell.vert_start", &c.vertex_start);
        e.u32s("cell.cell_faces", &c.cell_face_start);
        e.u32s("cell.face_start", &c.face_start);
        e.u32s("cell.face_verts", &c.face_vertices);
        e.i64s("cell.face_nb", &c.face_neighbour);
        e.f64s("cell.face_area", &c.face_area);
        let payload = e.buf;
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(&SPECIMEN_MAGIC);
        out.extend_from_slice(&SPECIMEN_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Parses a specimen file's bytes; `Err` says why it is refused.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < HEADER_LEN {
            return Err(format!(
                "not a specimen file: {} bytes, shorter than the {HEADER_LEN}-byte header",
                bytes.len()
            ));
        }
        if bytes[..8] != SPECIMEN_MAGIC {
            return Err("not a specimen file (wrong magic bytes)".to_string());
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != SPECIMEN_FORMAT_VERSION {
            return Err(format!(
                "specimen file format version {version}; this build reads version {SPECIMEN_FORMAT_VERSION} only (prepare the specimen again)"
            ));
        }
        let len = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
        let have = (bytes.len() - HEADER_LEN) as u64;
        if len != have {
            return Err(if have < len {
                format!("truncated: payload of {have} bytes, header says {len}")
            } else {
                format!("{} bytes after the payload of {len} bytes", have - len)
            });
        }
        let crc = u32::from_le_bytes(bytes[24..28].try_into().expect("4 bytes"));
        let payload = &bytes[HEADER_LEN..];
        let actual = crc32fast::hash(payload);
        if crc != actual {
            return Err(format!(
                "corrupt: payload checksum {actual:08x}, header says {crc:08x}"
            ));
        }
        let mut d = Dec {
            buf: payload,
            pos: 0,
        };
        let meta: Meta = serde_json::from_slice(d.bytes("meta")?)
            .map_err(|e| format!("metadata section: {e}"))?;
        if meta.version != SPECIMEN_FORMAT_VERSION {
            return Err(format!(
                "metadata says format version {}, header {SPECIMEN_FORMAT_VERSION}",
                meta.version
            ));
        }
        let elements = Elements {
            centroid: d.vec3s("el.centroid")?,
            sphere_centre: d.vec3s("el.sphere_centre")?,
            radius: d.f64s("el.radius")?,
            volume: d.f64s("el.volume")?,
            inertia: d.vec3s("el.inertia")?,
            orientation: d.quats("el.orientation")?,
            boundary_area: d.f64s("el.boundary_area")?,
        };
        let bonds = Bonds {
            i: d.u32s("bond.i")?,
            j: d.u32s("bond.j")?,
            l0: d.f64s("bond.l0")?,
            l0_free: d.f64s("bond.l0_free")?,
            r_mean: d.f64s("bond.r_mean")?,
            a_vorono: d.f64s("bond.a_vorono")?,
        };
        let sets = ElementSets {
            bottom: d.u32s("set.bottom")?,
            top: d.u32s("set.top")?,
            gauge_low: d.u32s("set.gauge_low")?,
            gauge_high: d.u32s("set.gauge_high")?,
            named: (meta.set_names.iter().enumerate())
                .map(|(k, name)| {
                    Ok(NamedSet {
                        elements: d.u32s(&format!("set.named.{k}"))?,
                        name: name.clone(),
                    })
                })
                .collect::<Result<_, String>>()?,
        };
        let cells = CellMeshes {
            vertices: d.vec3s("cell.vertices")?,
            vertex_start: d.u32s("cell.vert_start")?,
            cell_face_start: d.u32s("cell.cell_faces")?,
            face_start: d.u32s("cell.face_start")?,
            face_vertices: d.u32s("cell.face_verts")?,
            face_neighbour: d.i64s("cell.face_nb")?,
            face_area: d.f64s("cell.face_area")?,
        };
        if d.pos != payload.len() {
            return Err(format!(
                "{} unexpected bytes after the last section",
                payload.len() - d.pos
            ));
        }
        let s = Specimen {
            spec: meta.spec,
            domain: meta.domain,
            elements,
            bonds,
            sets,
            packing: meta.packing,
            cells,
        };
        s.check_consistency()?;
        Ok(s)
    }

    /// Saves the specimen file (versioned, checksummed), atomically.
    pub fn save(&self, path: &Path) -> Result<(), GeometryError> {
        let bytes = self.to_bytes();
        write_atomic(path, |w| w.write_all(&bytes))
    }

    /// Loads a specimen file; refuses a wrong version, a corrupt or truncated
    /// file or inconsistent content with a message saying which.
    pub fn load(path: &Path) -> Result<Self, GeometryError> {
        let bytes = std::fs::read(path).map_err(|e| GeometryError::io(path, e))?;
        Self::from_bytes(&bytes).map_err(|r| GeometryError::format(path, r))
    }

    /// Checks that the arrays are consistent with each other (lengths, ids,
    /// offsets, finite positive values) and that the spec validates.
    pub fn check_consistency(&self) -> Result<(), String> {
        let errs = self.spec.validate("spec");
        if !errs.is_empty() {
            return Err(format!(
                "spec does not validate: {}",
                errs.iter()
                    .map(|e| e.to_string())
                    .collect::<Vec<_>>()
                    .join("; ")
            ));
        }
        let el = &self.elements;
        let n = el.centroid.len();
        let lens = [
            ("sphere_centre", el.sphere_centre.len()),
            ("radius", el.radius.len()),
            ("volume", el.volume.len()),
            ("inertia", el.inertia.len()),
            ("orientation", el.orientation.len()),
            ("boundary_area", el.boundary_area.len()),
        ];
        for (name, l) in lens {
            if l != n {
                return Err(format!("elements.{name} has {l} entries, centroid {n}"));
            }
        }
        if self.packing.elements != n {
            return Err(format!(
                "packing statistics count {} elements, arrays {n}",
                self.packing.elements
            ));
        }
        let finite3 = |v: &DVec3| v.is_finite();
        if !el.centroid.iter().all(finite3) || !el.sphere_centre.iter().all(finite3) {
            return Err("non-finite element position".to_string());
        }
        if !el.radius.iter().all(|r| r.is_finite() && *r > 0.0) {
            return Err("element radius not finite and > 0".to_string());
        }
        if !el.volume.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err("element volume not finite and > 0".to_string());
        }
        if !el
            .inertia
            .iter()
            .all(|v| v.is_finite() && v.min_element() > 0.0)
        {
            return Err("element inertia not finite and > 0".to_string());
        }
        if !el
            .orientation
            .iter()
            .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-9)
        {
            return Err("element orientation not a unit quaternion".to_string());
        }
        let b = &self.bonds;
        let m = b.i.len();
        for (name, l) in [
            ("j", b.j.len()),
            ("l0", b.l0.len()),
            ("l0_free", b.l0_free.len()),
            ("r_mean", b.r_mean.len()),
            ("a_vorono", b.a_vorono.len()),
        ] {
            if l != m {
                return Err(format!("bonds.{name} has {l} entries, bonds.i {m}"));
            }
        }
        if self.packing.bonds != m {
            return Err(format!(
                "packing statistics count {} bonds, arrays {m}",
                self.packing.bonds
            ));
        }
        for k in 0..m {
            let (i, j) = (b.i[k], b.j[k]);
            if i >= j || j as usize >= n {
                return Err(format!("bond {k} joins {i} and {j} (need i < j < {n})"));
            }
            if k > 0 && (b.i[k - 1], b.j[k - 1]) >= (i, j) {
                return Err(format!("bonds not sorted by (i, j) at bond {k}"));
            }
            for (name, v) in [
                ("l0", b.l0[k]),
                ("l0_free", b.l0_free[k]),
                ("r_mean", b.r_mean[k]),
                ("a_vorono", b.a_vorono[k]),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("bond {k}: {name} = {v} (need finite > 0)"));
                }
            }
            if b.l0_free[k] < b.l0[k] {
                return Err(format!(
                    "bond {k}: l0_free = {} < l0 = {} (a prestrain is a compression or zero)",
                    b.l0_free[k], b.l0[k]
                ));
            }
        }
        for (name, ids) in self.sets.all() {
            if ids.windows(2).any(|w| w[0] >= w[1]) || ids.iter().any(|&k| k as usize >= n) {
                return Err(format!("set {name} not sorted ids < {n}"));
            }
        }
        let c = &self.cells;
        let check_offsets = |name: &str, off: &[u32], count: usize, total: usize| {
            if off.len() != count + 1
                || off[0] != 0
                || off.windows(2).any(|w| w[0] > w[1])
                || off[count] as usize != total
            {
                Err(format!(
                    "cells.{name}: not {} increasing offsets from 0 to {total}",
                    count + 1
                ))
            } else {
                Ok(())
            }
        };
        check_offsets("vertex_start", &c.vertex_start, n, c.vertices.len())?;
        let nf = c.face_neighbour.len();
        check_offsets("cell_face_start", &c.cell_face_start, n, nf)?;
        check_offsets("face_start", &c.face_start, nf, c.face_vertices.len())?;
        if c.face_area.len() != nf {
            return Err(format!(
                "cells.face_area has {} entries, faces {nf}",
                c.face_area.len()
            ));
        }
        for cell in 0..n {
            let (v0, v1) = (c.vertex_start[cell], c.vertex_start[cell + 1]);
            for f in c.faces(cell) {
                let fv = c.face(f);
                if fv.len() < 3 || fv.iter().any(|&k| k < v0 || k >= v1) {
                    return Err(format!("cell {cell}: face {f} has bad vertex ids"));
                }
                let nb = c.face_neighbour[f];
                // The lowest surface id: a face cut by the domain's surface.
                if nb < crate::CLIP_FACE || nb >= n as i64 {
                    return Err(format!("cell {cell}: face {f} has neighbour {nb}"));
                }
            }
        }
        if !c.vertices.iter().all(finite3) || !c.face_area.iter().all(|a| a.is_finite()) {
            return Err("non-finite cell vertex or face area".to_string());
        }
        Ok(())
    }

    /// Writes `elements.csv`, `bonds.csv`, `specimen.json`, `cells.vtu` and
    /// the reloadable [`SPECIMEN_FILE`] into `dir` (created if missing), each
    /// atomically. `density` (kg/m^3) gives the mass column, `r_mu` the
    /// `r_beam` and `a_beam` columns (docs/model.md section 1).
    pub fn write_files(&self, dir: &Path, density: f64, r_mu: f64) -> Result<(), GeometryError> {
        std::fs::create_dir_all(dir).map_err(|e| GeometryError::io(dir, e))?;
        self.save(&dir.join(SPECIMEN_FILE))?;
        write_atomic(&dir.join("elements.csv"), |w| {
            self.write_elements_csv(w, density)
        })?;
        write_atomic(&dir.join("bonds.csv"), |w| self.write_bonds_csv(w, r_mu))?;
        let json =
            serde_json::to_vec_pretty(&self.summary(density, r_mu)).expect("summary serialises");
        write_atomic(&dir.join("specimen.json"), |w| {
            w.write_all(&json)?;
            w.write_all(b"\n")
        })?;
        write_atomic(&dir.join("cells.vtu"), |w| self.write_vtu(w))?;
        Ok(())
    }

    /// `elements.csv`:
    /// `id,x,y,z,sphere_x,sphere_y,sphere_z,radius,volume,mass,set` (x, y,
    /// z: the cell centroid in m; `sphere_*` and radius: the packing
    /// sphere, the generator of the radical tessellation, so that the cells
    /// can be rebuilt from the file alone, e.g. with `voro++ -r`; set labels
    /// as [`ElementSets::labels`]).
    pub fn write_elements_csv(&self, w: &mut dyn Write, density: f64) -> std::io::Result<()> {
        let el = &self.elements;
        let labels = self.sets.labels(el.len());
        writeln!(
            w,
            "id,x,y,z,sphere_x,sphere_y,sphere_z,radius,volume,mass,set"
        )?;
        let mut line = String::new();
        for (k, label) in labels.iter().enumerate() {
            line.clear();
            let (c, g) = (el.centroid[k], el.sphere_centre[k]);
            let _ = writeln!(
                line,
                "{k},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{}",
                c.x,
                c.y,
                c.z,
                g.x,
                g.y,
                g.z,
                el.radius[k],
                el.volume[k],
                el.mass(k, density),
                label
            );
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }

    /// `bonds.csv`: `i,j,l0,r_beam,a_beam,a_vorono` (SI units).
    pub fn write_bonds_csv(&self, w: &mut dyn Write, r_mu: f64) -> std::io::Result<()> {
        let b = &self.bonds;
        writeln!(w, "i,j,l0,r_beam,a_beam,a_vorono")?;
        let mut line = String::new();
        for k in 0..b.len() {
            line.clear();
            let _ = writeln!(
                line,
                "{},{},{:e},{:e},{:e},{:e}",
                b.i[k],
                b.j[k],
                b.l0[k],
                b.r_beam(k, r_mu),
                b.a_beam(k, r_mu),
                b.a_vorono[k]
            );
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }

    /// The content of `specimen.json`.
    pub fn summary(&self, density: f64, r_mu: f64) -> SpecimenSummary {
        SpecimenSummary {
            format: "dem-geometry specimen summary".to_string(),
            specimen_file: SPECIMEN_FILE.to_string(),
            specimen_file_version: SPECIMEN_FORMAT_VERSION,
            box_min: self.domain.box_min.to_array(),
            box_max: self.domain.box_max.to_array(),
            notches: self
                .domain
                .notches
                .iter()
                .map(|n| NotchSummary {
                    min: n.min.to_array(),
                    max: n.max.to_array(),
                })
                .collect(),
            net_section_area: self.domain.net_section_area,
            gauge_length: self.domain.gauge_length,
            counts: Counts {
                spheres: self.packing.spheres,
                removed_in_notches: self.packing.removed_in_notches,
                elements: self.elements.len(),
                bonds: self.bonds.len(),
                faces: self.cells.face_neighbour.len(),
                bottom: self.sets.bottom.len(),
                top: self.sets.top.len(),
                gauge_low: self.sets.gauge_low.len(),
                gauge_high: self.sets.gauge_high.len(),
            },
            volume: self.elements.volume.iter().sum(),
            mean_diameter: 2.0 * self.packing.mean_radius,
            density,
            r_mu,
            packing: self.packing.clone(),
            spec: self.spec.clone(),
        }
    }

    /// `cells.vtu`: the kept cells as VTK polyhedra (cell type 42, `faces` /
    /// `faceoffsets` arrays), base64 binary, with cell data `id`, `volume`,
    /// `radius`, `set` (bits 1 bottom, 2 top, 4 gauge_low, 8 gauge_high) and
    /// per named set `set_<name>` (1 in the set, 0 not).
    /// The cells are ordered by vertex count, then element id (meshio 5.3
    /// matches polyhedron cell data only in that order); the `id` array gives
    /// each cell's element id. Points are the cells' own vertices (not shared).
    pub fn write_vtu(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let c = &self.cells;
        let n = c.len();
        // Cells ordered by vertex count, then id: meshio 5.3 groups polyhedra
        // by vertex count and only matches their cell data in that order.
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&k| (c.vertex_start[k + 1] - c.vertex_start[k], k));
        let points: Vec<f64> = c.vertices.iter().flat_map(|v| v.to_array()).collect();
        let mut grid = dem_io::vtu::Grid {
            points: &points,
            ..Default::default()
        };
        let (mut faces, mut faceoffsets) = (Vec::new(), Vec::with_capacity(n));
        for &cell in &order {
            let vertices = c.vertex_start[cell]..c.vertex_start[cell + 1];
            grid.connectivity.extend(vertices.map(i64::from));
            grid.offsets.push(grid.connectivity.len() as i64);
            grid.types.push(dem_io::vtu::POLYHEDRON);
            let fr = c.faces(cell);
            faces.push(fr.len() as i64);
            for f in fr {
                let fv = c.face(f);
                faces.push(fv.len() as i64);
                faces.extend(fv.iter().map(|&k| i64::from(k)));
            }
            faceoffsets.push(faces.len() as i64);
        }
        grid.faces = Some((faces, faceoffsets));
        let ids: Vec<i64> = order.iter().map(|&k| k as i64).collect();
        let volume: Vec<f64> = order.iter().map(|&k| self.elements.volume[k]).collect();
        let radius: Vec<f64> = order.iter().map(|&k| self.elements.radius[k]).collect();
        let sets: Vec<(String, Vec<i32>)> = (self.sets.vtk_arrays(n).into_iter())
            .map(|(name, v)| (name, order.iter().map(|&k| v[k]).collect()))
            .collect();
        use dem_io::vtu::Array;
        grid.cell_data = vec![
            Array::i64("id", 1, &ids),
            Array::f64("volume", 1, &volume),
            Array::f64("radius", 1, &radius),
        ];
        (grid.cell_data).extend(sets.iter().map(|(name, v)| Array::i32(name, 1, v)));
        grid.write(w)
    }
}

/// A notch in `specimen.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NotchSummary {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

/// Counts in `specimen.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// Spheres packed.
    pub spheres: usize,
    /// Spheres removed in the notches.
    pub removed_in_notches: usize,
    /// Elements kept.
    pub elements: usize,
    /// Bonds.
    pub bonds: usize,
    /// Faces of the kept cells.
    pub faces: usize,
    /// Elements of the bottom platen set.
    pub bottom: usize,
    /// Elements of the top platen set.
    pub top: usize,
    /// Elements of the lower gauge set.
    pub gauge_low: usize,
    /// Elements of the upper gauge set.
    pub gauge_high: usize,
}

/// The content of `specimen.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecimenSummary {
    /// `"dem-geometry specimen summary"`.
    pub format: String,
    /// Name of the reloadable specimen file next to it.
    pub specimen_file: String,
    /// Its format version.
    pub specimen_file_version: u32,
    /// Lower corner of the box (m).
    pub box_min: [f64; 3],
    /// Upper corner of the box (m).
    pub box_max: [f64; 3],
    /// The notches (boxes, m).
    pub notches: Vec<NotchSummary>,
    /// Area of the narrowest y-section (m^2).
    pub net_section_area: f64,
    /// Gauge length (m).
    pub gauge_length: f64,
    /// Counts.
    pub counts: Counts,
    /// Sum of the kept cell volumes (m^3).
    pub volume: f64,
    /// Mean sphere diameter (m).
    pub mean_diameter: f64,
    /// Density used for `elements.csv` (kg/m^3).
    pub density: f64,
    /// `r_mu` used for `bonds.csv`.
    pub r_mu: f64,
    /// Packing statistics.
    pub packing: PackingStats,
    /// The specimen description.
    pub spec: SpecimenSpec,
}
