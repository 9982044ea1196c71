//! Whether the CPU running this build has the instruction sets it was
//! compiled for.
//!
//! The workspace builds x86-64 code for x86-64-v3 (AVX2, FMA, ...; see
//! `.cargo/config.toml`). On an older CPU such a binary would die of an
//! illegal instruction somewhere in the run; `dem-run` checks first and
//! says how to rebuild instead. The CPU is read with CPUID (`raw-cpuid`):
//! std's `is_x86_feature_detected!` answers true for every feature the
//! build enables, whatever the CPU, so it cannot make this check.

/// The x86-64 features this build was compiled to use (those x86-64-v2 and
/// -v3 add to the baseline), each with whether the running CPU has it.
/// Empty on other architectures and for a baseline build.
pub fn compiled_features() -> Vec<(&'static str, bool)> {
    #[allow(unused_mut)]
    let mut features = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        let cpu = raw_cpuid::CpuId::new();
        let basic = cpu.get_feature_info();
        let extended = cpu.get_extended_feature_info();
        let amd_intel = cpu.get_extended_processor_and_feature_identifiers();
        let b = |f: fn(&raw_cpuid::FeatureInfo) -> bool| basic.as_ref().is_some_and(f);
        let e = |f: fn(&raw_cpuid::ExtendedFeatures) -> bool| extended.as_ref().is_some_and(f);
        macro_rules! check {
            ($($name:tt => $present:expr),* $(,)?) => {$(
                if cfg!(target_feature = $name) {
                    features.push(($name, $present));
                }
            )*};
        }
        check!(
            "sse3" => b(|f| f.has_sse3()),
            "ssse3" => b(|f| f.has_ssse3()),
            "sse4.1" => b(|f| f.has_sse41()),
            "sse4.2" => b(|f| f.has_sse42()),
            "popcnt" => b(|f| f.has_popcnt()),
            "cmpxchg16b" => b(|f| f.has_cmpxchg16b()),
            "avx" => b(|f| f.has_avx()),
            "fma" => b(|f| f.has_fma()),
            "movbe" => b(|f| f.has_movbe()),
            "f16c" => b(|f| f.has_f16c()),
            "xsave" => b(|f| f.has_xsave()),
            "avx2" => e(|f| f.has_avx2()),
            "bmi1" => e(|f| f.has_bmi1()),
            "bmi2" => e(|f| f.has_bmi2()),
            "lzcnt" => amd_intel.as_ref().is_some_and(|f| f.has_lzcnt()),
        );
    }
    features
}

/// The error to print when `features` (as [`compiled_features`] gives
/// them) include some the CPU lacks; `None` when it has them all.
pub fn missing_features_error(features: &[(&str, bool)]) -> Option<String> {
    let missing: Vec<&str> = features
        .iter()
        .filter(|(_, present)| !present)
        .map(|(name, _)| *name)
        .collect();
    if missing.is_empty() {
        return None;
    }
    Some(format!(
        "error: this build of dem-run uses instructions this CPU does not have ({}). \
         The workspace builds for x86-64-v3 by default (.cargo/config.toml). Rebuild for \
         any x86-64 CPU with\n  RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release\n\
         Its results are bit-identical to the default build's; it steps 1.2-1.5x slower.",
        missing.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_feature_is_named_with_the_rebuild_command() {
        let e = missing_features_error(&[("avx2", false), ("fma", true), ("bmi2", false)])
            .expect("two features missing");
        assert!(e.contains("(avx2, bmi2)"), "{e}");
        assert!(e.contains("target-cpu=x86-64\""), "{e}");
        assert!(!e.contains("fma"), "{e}");
    }

    #[test]
    fn nothing_missing_is_no_error() {
        assert_eq!(missing_features_error(&[("avx2", true)]), None);
        assert_eq!(missing_features_error(&[]), None);
    }

    #[test]
    fn this_machine_runs_this_build() {
        // The test runs this build's code, so the CPU has its features:
        // CPUID must say so for each one compiled in.
        let features = compiled_features();
        assert_eq!(missing_features_error(&features), None, "{features:?}");
        if cfg!(all(target_arch = "x86_64", target_feature = "avx2")) {
            assert!(features.contains(&("avx2", true)), "{features:?}");
            assert!(features.contains(&("fma", true)), "{features:?}");
        }
    }
}
