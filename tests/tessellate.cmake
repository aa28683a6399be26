deepref_test(tessellate_test
  SOURCES tessellate_limit_test.cpp tessellate_dicing_test.cpp tessellate_crack_test.cpp
          tessellate_displace_test.cpp tessellate_scene_test.cpp
          tessellate_robustness_test.cpp
  LIBS deepref_tessellate LABEL unit)
deepref_test(tessellate_render_test SOURCES tessellate_render_test.cpp
  LIBS deepref_renderer deepref_exr LABEL render)
deepref_test(shade_at_test SOURCES shade_at_test.cpp LIBS deepref_renderer deepref_exr LABEL render)
deepref_test(shade_at_cli_test SOURCES shade_at_cli_test.cpp
  LIBS deepref_exr nlohmann_json::nlohmann_json LABEL tool NEEDS_CLI)
