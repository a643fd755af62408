//! The ground truth: what the world really did, for the tests and the operator's records
//! (the cell never reads it).

use cell_shared::messages::GroundTruth;

use super::Plant;

impl Plant {
    /// The ground truth to publish: its recent peak speed then starts a new window.
    pub fn publish_ground_truth(&mut self) -> GroundTruth {
        let truth = self.ground_truth();
        self.recent_peak_slide_speed_m_per_s = self.slide_v_m_per_s.abs();
        truth
    }

    pub fn ground_truth(&self) -> GroundTruth {
        let centre = self.part_position_m
            + super::rotated(self.sensors.form_circle.centre_m, self.part_angle_rad.sin_cos());
        GroundTruth {
            time_ns: self.time_ns,
            sequence: self.sequence,
            part_x_m: centre.x,
            part_y_m: centre.y,
            part_roundness_m: self.sensors.form_circle.roundness_m,
            part_speed_m_per_s: self.part_velocity_m_per_s.norm(),
            part_angle_rad: self.part_angle_rad,
            part_spin_rad_per_s: self.part_spin_rad_per_s,
            slide_position_m: self.slide_x_m,
            slide_velocity_m_per_s: self.slide_v_m_per_s,
            table_angle_rad: self.table_angle_rad,
            table_velocity_rad_per_s: self.table_rate_rad_per_s,
            contact_force_n: self.contact_force_n,
            contacts: self.contacts,
            last_contact_duration_s: self.last_contact_duration_s,
            last_contact_peak_force_n: self.last_contact_peak_n,
            last_contact_slide_velocity_before_m_per_s: self.contact_slide_velocity_before,
            last_contact_slide_velocity_after_m_per_s: self.contact_slide_velocity_after,
            friction_scale: self.friction_scale,
            restitution: self.restitution_now,
            peak_slide_speed_m_per_s: self.peak_slide_speed_m_per_s,
            recent_peak_slide_speed_m_per_s: self.recent_peak_slide_speed_m_per_s,
            hard_stop_hits: self.hard_stop_hits,
            flags: self.flags,
            _reserved: 0,
        }
    }

    pub fn time_ns(&self) -> u64 {
        self.time_ns
    }

    pub fn contacts(&self) -> u64 {
        self.contacts
    }

    /// Plant time the last contact began (the truth a detector's onset is judged by).
    pub fn last_contact_started_s(&self) -> f64 {
        self.contact_started_s
    }

    pub fn part_stuck(&self) -> bool {
        self.part_stuck
    }
}
