//! The C ABI's tests, one binary (see each module's own doc): the library
//! against its header, and real C and C++ programs against both.

mod abi;
mod c_clients;
mod common;
mod fuzz;
