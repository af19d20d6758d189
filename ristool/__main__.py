from ristool.cli import main

main()
