//! The figure eight of the latency harnesses: 3 m wide, one lap in 6.3 s; its bends need more
//! than the 4 A limit they run with.

use ddmpc::FigureEight;

pub fn figure_eight(duration_s: f64) -> FigureEight {
    FigureEight {
        amplitude_m: 1.5,
        angular_rate_rad_s: 1.0,
        duration_s,
    }
}
