//! meniscus-io (work in progress).
