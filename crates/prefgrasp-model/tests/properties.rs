//! Property tests: predicted ranks are permutations, metrics stay in range,
//! splits partition the examples.

use prefgrasp_model::metrics::{kendall_tau, predicted_ranks};
use prefgrasp_model::prelude::*;
use proptest::prelude::*;

fn is_permutation(r: &[u32]) -> bool {
    let mut s = r.to_vec();
    s.sort_unstable();
    s.iter().enumerate().all(|(i, &v)| v as usize == i + 1)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn reranking_is_a_permutation(outputs in prop::collection::vec(prop_oneof![-1e6..1e6f64, Just(0.0), Just(1.0)], 2..8)) {
        let r = predicted_ranks(&outputs);
        prop_assert!(is_permutation(&r));
        // lower output = better rank
        for i in 0..outputs.len() {
            for j in 0..outputs.len() {
                if outputs[i] < outputs[j] {
                    prop_assert!(r[i] < r[j]);
                }
            }
        }
        prop_assert!((kendall_tau(&r, &r) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn model_predictions_are_permutations(
        seed in 0u64..1000,
        k in 2usize..5,
        m in 1usize..4,
        scale in 0.1f64..100.0,
    ) {
        let model = PreferenceModel::new(k, m, &[5], seed).unwrap();
        let x: Vec<f64> = (0..k * m).map(|i| ((i as f64 + seed as f64) * 0.37).sin() * scale).collect();
        let r = model.rank(&x).unwrap();
        prop_assert!(is_permutation(&r.ranks));
        prop_assert_eq!(r.order().len(), k);
        prop_assert_eq!(r.order()[0], r.most_preferred());
    }

    #[test]
    fn metrics_are_in_range(seed in 0u64..500, n in 1usize..40) {
        let data = prefgrasp_model::synthetic::LinearUtilityProblem::default()
            .examples(n)
            .random_rank(0.5)
            .generate(seed)
            .unwrap();
        let m = PreferenceModel::new(3, 5, &[4], seed).unwrap().evaluate(&data).unwrap();
        for v in [m.accuracy, m.least_preferred_accuracy, m.top1_accuracy] {
            prop_assert!((0.0..=1.0).contains(&v));
        }
        prop_assert!(m.accuracy <= m.least_preferred_accuracy + 1e-12);
        prop_assert!(m.accuracy <= m.top1_accuracy + 1e-12);
        prop_assert!((-1.0..=1.0).contains(&m.kendall_tau));
        prop_assert!(m.rms_rank_error >= 0.0);
        prop_assert_eq!(m.examples, n);
    }

    #[test]
    fn splits_partition_the_examples(seed in 0u64..500, n in 0usize..200, by_group in any::<bool>()) {
        let data = prefgrasp_model::synthetic::LinearUtilityProblem::default().examples(n).generate(seed).unwrap();
        let s = if by_group {
            data.split_by_group(GroupBy::Subject, SplitFractions::default(), seed)
        } else {
            data.split(SplitFractions::default(), seed)
        };
        let mut all: Vec<usize> = s.train.iter().chain(&s.validation).chain(&s.test).copied().collect();
        all.sort_unstable();
        prop_assert_eq!(all, (0..n).collect::<Vec<_>>());
    }
}
