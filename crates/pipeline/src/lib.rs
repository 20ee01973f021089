//! meniscus-pipeline (work in progress).
