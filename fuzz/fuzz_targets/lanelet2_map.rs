//! Lanelet2 maps: OSM XML text (seeded with small hand-made maps) read and rasterized as the
//! node's `map.lanelet2_path` is, at 1 m and with at most 2²⁰ cells a layer (the node's budget,
//! 2²⁶, takes a second to fill in a release build and a minute instrumented: a fuzzed extent
//! must not make every execution that slow; the budget's refusal is the same code); the raster
//! is then resampled into a small BEV grid at the map's corner.
#![no_main]

use interaction_transformer::map::{Lanelet2Options, MapRaster};
use interaction_transformer_fuzz::check;
use libfuzzer_sys::fuzz_target;
use nalgebra::Isometry3;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let options = Lanelet2Options {
        origin_deg: Some([49.0, 8.4]),
        resolution_m: 1.0,
        max_cells: 1 << 20,
        ..Lanelet2Options::default()
    };
    if let Ok((raster, summary)) = MapRaster::from_lanelet2(text, &options) {
        assert!(
            summary.lanelets + summary.areas > 0,
            "a raster has something drivable"
        );
        let [x, y] = summary.min_m;
        check::rasterize(&raster, &Isometry3::translation(x, y, 0.0));
    }
});
