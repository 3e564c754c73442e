//! Integration tests on real clips from ../shared/data.
