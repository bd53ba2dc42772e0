//! Helpers shared by the unit tests: tiny network configurations that keep tests fast.

use agent::{AgentConfig, AuxSet};

/// A tiny agent on 72×96 views with the given auxiliary set.
pub fn tiny_agent_config(aux: AuxSet) -> AgentConfig {
    AgentConfig {
        aux,
        sizes: crate::batch::tiny_sizes(),
        ..AgentConfig::default()
    }
}
