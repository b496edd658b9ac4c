"""The research side, apart from the runtime: the benchmark (`evaluate`), training
(`train`), the paper authors' Keras networks (`keras`) and pictures (`draw`). The robot
runtime never imports it."""
