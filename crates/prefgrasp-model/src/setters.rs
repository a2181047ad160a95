//! The builder setters of the trainers' settings ([`crate::BaselineConfig`],
//! [`crate::SmuConfig`]), written once.

/// `setters!(Type { field: Ty, ... })` writes, for each field,
/// `pub fn field(mut self, field: Ty) -> Self` that sets it, documented
/// "Sets [`Type::field`]."; `setters!(Type: train)` writes `loss` and
/// `optimizer`, which set those of the `train` field (a
/// [`crate::TrainConfig`]).
macro_rules! setters {
    ($ty:ident { $($field:ident: $t:ty),* $(,)? }) => {
        impl $ty {
            $(
                #[doc = concat!("Sets [`", stringify!($ty), "::", stringify!($field), "`].")]
                pub fn $field(mut self, $field: $t) -> Self {
                    self.$field = $field;
                    self
                }
            )*
        }
    };
    ($ty:ident: train) => {
        impl $ty {
            #[doc = concat!("Sets the loss of [`", stringify!($ty), "::train`].")]
            pub fn loss(mut self, loss: $crate::train::Loss) -> Self {
                self.train.loss = loss;
                self
            }
            #[doc = concat!("Sets the optimiser of [`", stringify!($ty), "::train`].")]
            pub fn optimizer(mut self, optimizer: $crate::optim::Optimizer) -> Self {
                self.train.optimizer = optimizer;
                self
            }
        }
    };
}
