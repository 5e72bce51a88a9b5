//! Fuzz target: arbitrary bytes → `viscera::io::parse_vtu` and `parse_vtp`.
//!
//! Asserts that parsing never panics; that an accepted mesh has one id per node,
//! finite positions and every element index in range; that `MeshInfo::of` does not
//! panic on it; and that writing its tets as a `.vtu`, and its triangles as a `.vtp`
//! (the encoding picked by the input's first byte), and reading those back gives the
//! same positions and elements.

#![no_main]

mod parse_common;

use libfuzzer_sys::fuzz_target;
use parse_common::{check_mesh, reread, tets};
use viscera::geometry::TriMesh;
use viscera::io::{parse_vtp, parse_vtu, write_vtp, write_vtu, ImportOptions, VtkXmlEncoding};

fuzz_target!(|data: &[u8]| {
    let opts = ImportOptions::default();
    let enc = match data.first().map_or(0, |b| b % 5) {
        0 => VtkXmlEncoding::Ascii,
        1 => VtkXmlEncoding::Binary,
        2 => VtkXmlEncoding::BinaryZlib,
        3 => VtkXmlEncoding::Appended,
        _ => VtkXmlEncoding::AppendedZlib,
    };
    for m in [parse_vtu(data, &opts), parse_vtp(data, &opts)]
        .into_iter()
        .flatten()
    {
        check_mesh(&m);
        let mut out = Vec::new();
        write_vtu(&mut out, &tets(&m), enc).expect("a parsed mesh writes");
        let back = reread(parse_vtu(&out, &opts));
        assert_eq!(back.positions, m.positions);
        assert_eq!(back.tets, m.tets);
        out.clear();
        let surface = TriMesh {
            positions: m.positions.clone(),
            triangles: m.triangles.clone(),
        };
        write_vtp(&mut out, &surface, enc).expect("a parsed mesh writes");
        let back = reread(parse_vtp(&out, &opts));
        assert_eq!(back.positions, m.positions);
        assert_eq!(back.triangles, m.triangles);
    }
});
