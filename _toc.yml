# Only the files listed here are built.
format: jb-book
root: book/00_preface
parts:
  - caption: The port world
    numbered: true
    chapters:
      - file: book/01_port_grid_world
  - caption: The learners
    numbered: true
    chapters:
      - file: book/02_tabular_q_learning
      - file: book/03_dqn
      - file: book/04_double_dqn
      - file: book/05_prioritized_replay
      - file: book/06_dynamic_epsilon
      - file: book/07_population_based_training
  - caption: Docking
    numbered: true
    chapters:
      - file: book/08_improved_learner
      - file: book/09_wind_and_expansion
      - file: book/10_final_route
      - file: book/11_dalian
  - caption: Reference
    chapters:
      - file: book/glossary
      - file: book/bibliography
  - caption: "Reference: measurements"
    chapters:
      - file: book/benchmarks
