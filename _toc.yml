# The paper's section order. A section that has not landed yet is a page that says so.
format: jb-book
root: book/intro
parts:
  - caption: Front matter
    chapters:
      - file: book/notation
      - file: book/paper_figures
      - file: book/schematics
  - caption: Discrete-time dynamics (paper §2)
    chapters:
      - file: book/beverton_holt
      - file: book/predator_prey
      - file: book/inventory
  - caption: Continuous-time dynamics (paper §3)
    chapters:
      - file: book/block_move
      - file: book/microbiome
      - file: book/kuramoto
  - caption: Beyond open-loop training (paper §4–5)
    chapters:
      - file: book/mpc
      - file: book/conformal
  - caption: Back matter
    chapters:
      - file: book/conclusions
      - file: book/scorecard
      - file: book/seed_studies
      - file: book/errata
  - caption: Using the library
    chapters:
      - file: book/own_system
      - file: book/performance
      - file: book/api
  - caption: References
    chapters:
      - file: book/bibliography
