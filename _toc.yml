# Only the files listed here are built.
format: jb-book
root: book/00_preface
parts:
  - caption: The port world
    numbered: true
    chapters:
      - file: book/01_port_grid_world
