deepref_test(accel_test SOURCES accel_test.cpp LIBS deepref_accel LABEL unit)
deepref_test(sampler_test SOURCES sampler_test.cpp LIBS deepref_renderer LABEL unit)
deepref_test(film_test SOURCES film_test.cpp LIBS deepref_renderer LABEL unit)
deepref_test(surface_batch_test SOURCES surface_batch_test.cpp LIBS deepref_renderer LABEL unit)
deepref_test(render_trace_test SOURCES render_trace_test.cpp LIBS deepref_renderer deepref_exr LABEL render)
deepref_test(render_cli_test SOURCES render_cli_test.cpp
  LIBS deepref_exr PNG::PNG nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
deepref_test(render_flags_test SOURCES render_flags_test.cpp
  LIBS deepref_exr nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
# The render job (renderer/render_job.h): settings, overrides, limits, camera choice.
deepref_test(render_job_test SOURCES render_job_test.cpp LIBS deepref_renderer LABEL unit)
# Skinned and morphed glTF models rendered (renderer/scene/deform.cpp posing before the BVH).
deepref_test(render_deform_test SOURCES render_deform_test.cpp LIBS deepref_renderer deepref_exr LABEL render)
deepref_test(render_gltf_test SOURCES render_gltf_test.cpp LIBS deepref_renderer deepref_exr LABEL render)
deepref_test(render_parts_test SOURCES render_parts_test.cpp LIBS deepref_renderer LABEL unit)
# Points and curves (glTF POINTS, LINES, LINE_STRIP, LINE_LOOP as Embree spheres and round curves).
deepref_test(render_prims_test SOURCES render_prims_test.cpp LIBS deepref_renderer deepref_exr LABEL render)
deepref_test(render_prims_cli_test SOURCES render_prims_cli_test.cpp
  LIBS deepref_exr PNG::PNG nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
# OpenVDB volumes (docs/volumes.md): box against the analytic box, threads, merge against the joint render.
deepref_test(render_vdb_test SOURCES render_vdb_test.cpp LIBS deepref_exr LABEL tool NEEDS_CLI)
