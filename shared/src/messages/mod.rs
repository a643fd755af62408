//! Message payloads exchanged over iceoryx2. SI units everywhere; the unit is in each
//! field's name. Enumerations travel as `u32` codes (a foreign process may write any bit
//! pattern, so every receiver decodes with `from_code` and refuses unknown values).

/// Declares a `u32`-coded enumeration with a human description per variant.
macro_rules! coded_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:literal => $text:literal,)+ }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name { $($(#[$vmeta])* $variant = $code,)+ }

        impl $name {
            pub const ALL: &'static [$name] = &[$($name::$variant,)+];
            /// [`Self::describe`] of each of [`Self::ALL`].
            pub const DESCRIPTIONS: &'static [&'static str] = &[$($text,)+];
            pub fn code(self) -> u32 { self as u32 }
            pub fn from_code(code: u32) -> Option<Self> {
                match code { $($code => Some($name::$variant),)+ _ => None }
            }
            /// What the value means, for operators.
            pub fn describe(self) -> &'static str {
                match self { $($name::$variant => $text,)+ }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.describe())
            }
        }
    };
}

mod codes;
mod control;
mod cycle;
mod impulse;
mod servo;
mod status;
mod truth;
pub use codes::*;
pub use control::*;
pub use cycle::*;
pub use impulse::*;
pub use servo::*;
pub use status::*;
pub use truth::*;

#[cfg(test)]
mod tests {
    use super::*;

    /// The README names payload types by their pinned type names: each it names is current.
    #[test]
    fn the_readme_names_the_current_payload_types() {
        use iceoryx2::prelude::ZeroCopySend;
        // SAFETY: `type_name` returns the pinned name the derive was given; nothing else.
        let current: [&str; 12] = unsafe {
            [
                SensorSample::type_name(),
                DriveCommand::type_name(),
                LockstepAck::type_name(),
                ImpulseCommand::type_name(),
                ImpulseReport::type_name(),
                ControlRequest::type_name(),
                MotionStatus::type_name(),
                PlannerStatus::type_name(),
                PlantStatus::type_name(),
                GroundTruth::type_name(),
                CycleEvent::type_name(),
                RecorderStatus::type_name(),
            ]
        };
        let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
        let named: Vec<&str> = readme
            .match_indices("cell.")
            .filter_map(|(at, _)| {
                let rest = &readme[at..];
                let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '.')).unwrap_or(rest.len());
                let name = rest[..end].trim_end_matches('.');
                let versioned = name.rsplit('.').next().is_some_and(|v| v.starts_with('v') && v.len() > 1);
                (name.matches('.').count() == 2 && versioned).then_some(name)
            })
            .collect();
        assert!(!named.is_empty(), "the README names no payload type");
        for name in named {
            assert!(current.contains(&name), "the README names {name}, which is not a current payload type");
        }
    }

    #[test]
    fn strategy_names_parse_back_and_unknown_names_are_refused() {
        for &s in Strategy::ALL {
            assert_eq!(s.to_string().parse::<Strategy>(), Ok(s));
        }
        let err = "energy".parse::<Strategy>().unwrap_err();
        assert!(err.contains("`energy`") && err.contains("`energy-eq15`"), "{err}");
    }
}
