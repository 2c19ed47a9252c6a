//! Iso-contours (in progress).
