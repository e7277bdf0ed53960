//! Learning: replay buffer, networks, one off-policy core and one file of losses per algorithm.
//! Nothing here knows about MuJoCo; observations arrive as f32 rows.
pub mod adam;
pub mod agent;
pub mod blas;
pub mod buffer;
pub mod chain;
pub mod conv;
pub mod conv_direct;
pub mod ddpg;
pub mod denormals;
pub mod dense;
pub mod hyperparams;
pub mod layer_norm;
pub mod tensor_storage;
pub mod net_spec;
pub mod nets;
pub mod noise;
pub mod param_grads;
pub mod params;
pub mod policy;
pub mod precision;
pub mod sac;
pub mod scratch;
pub mod td3;
pub mod vector_loops;
