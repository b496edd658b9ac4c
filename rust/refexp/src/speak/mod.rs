//! Choosing what to say: the paper's learned method ([`learned`]), the KRREG baseline
//! ([`krreg`]) and the speaker that checks its words with both listeners ([`checked`]).

pub mod checked;
pub mod krreg;
pub mod learned;
