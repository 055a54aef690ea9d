//! Map inputs into the BEV grid. The first byte picks a GridMap in CDR (seeded from the bags'
//! maps), or road and lane OccupancyGrids drawn by the fuzzer; each decoded raster is then
//! resampled into a small BEV grid.
#![no_main]

use arbitrary::{Arbitrary, Unstructured};
use interaction_transformer::ros::msgs::grid_map_msgs::GridMap;
use interaction_transformer::ros::msgs::RosMessage;
use interaction_transformer_fuzz::arb::{ArbOccupancyGrid, ArbPose};
use interaction_transformer_fuzz::check;
use libfuzzer_sys::fuzz_target;

#[derive(Debug, Arbitrary)]
struct Grids {
    road: Option<ArbOccupancyGrid>,
    lane: Option<ArbOccupancyGrid>,
    /// Where base_link is in the map; the road grid's origin when not an isometry.
    base: ArbPose,
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    if mode % 2 == 0 {
        check::cdr_message(GridMap::TYPE_NAME, rest);
    } else if let Ok(grids) = Grids::arbitrary_take_rest(Unstructured::new(rest)) {
        let road = grids.road.as_ref().map(ArbOccupancyGrid::message);
        let lane = grids.lane.as_ref().map(ArbOccupancyGrid::message);
        check::occupancy_grids(road.as_ref(), lane.as_ref(), grids.base.isometry().as_ref());
    }
});
