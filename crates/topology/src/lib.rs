//! meniscus-topology (work in progress).
