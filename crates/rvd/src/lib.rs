//! meniscus-rvd (work in progress).
