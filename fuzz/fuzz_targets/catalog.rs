//! Crossing catalogue (GeoJSON) parser on arbitrary UTF-8 text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cat) = crossride::places::catalog::Catalog::parse(text, "fuzz.geojson") {
        for p in &cat.places {
            let _ = p.kind_str();
            let _ = p.window_m();
            let rails = p.rails_m();
            for x in rails {
                let _ = p.surface_m(x);
            }
            let _ = p.surface_m(0.0);
        }
    }
});
