//! Choosing what to say: the paper's learned method ([`learned`]), the KRREG baseline
//! ([`krreg`]) and the speaker that checks its words with both listeners ([`checked`]);
//! words that outlive their frame, for the stateful speaker ([`held`]).

pub mod checked;
pub mod held;
pub mod krreg;
pub mod learned;
